"""Command-line entry points ``record`` and ``play`` (rosbag2-compatible MCAP)."""

from __future__ import annotations


def record_main(argv: list[str] | None = None) -> int:
    """Record suite topics into a rosbag2-compatible MCAP bag."""
    raise SystemExit('record: not available yet')


def play_main(argv: list[str] | None = None) -> int:
    """Play a rosbag2 bag back with its original timing."""
    raise SystemExit('play: not available yet')
