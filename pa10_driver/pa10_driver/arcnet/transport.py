"""Frame transports: one small interface, a Linux raw ARCNET socket and a UDP datagram pipe.

A transport moves whole frames (the 4-byte ARCNET hard header included, protocol spec 1.3/1.4)
and preserves frame boundaries. The backend never sees sockets, so the tests swap the raw
socket for UDP on 127.0.0.1 to an emulator (spec 6.1).
"""

from __future__ import annotations

import abc
import contextlib
import select
import socket
import time

#: Linux ``ETH_P_ARCNET`` (include/uapi/linux/if_ether.h).
ETH_P_ARCNET = 0x001A
#: ``PACKET_OUTGOING`` packet type (linux/if_packet.h): a frame this host sent.
PACKET_OUTGOING = 4
#: Receive buffer [bytes]: larger than any ARCNET frame (raw-mode MTU 508 + header).
RECV_BUFFER = 1024


class TransportError(OSError):
    """The transport cannot be opened or used (no interface, no privilege, socket error)."""


class Transport(abc.ABC):
    """Send and receive whole frames."""

    @abc.abstractmethod
    def send(self, frame: bytes) -> None:
        """Send one frame. Raises :class:`TransportError` on a socket error."""

    @abc.abstractmethod
    def recv(self, timeout: float) -> bytes | None:
        """Return the next received frame, waiting at most ``timeout`` [s]; ``None`` on timeout."""

    def drain(self) -> int:
        """Discard every frame already received; return how many."""
        n = 0
        while self.recv(0.0) is not None:
            n += 1
        return n

    @abc.abstractmethod
    def close(self) -> None:
        """Release the socket. Safe to call twice."""

    def describe(self) -> str:
        """Human-readable endpoint, for logs."""
        return type(self).__name__


class _SocketTransport(Transport):
    """Shared receive logic over one non-blocking datagram-like socket."""

    def __init__(self, sock: socket.socket) -> None:
        self._sock: socket.socket | None = sock
        sock.setblocking(False)

    def _accept(self, frame: bytes, addr: object) -> bool:
        """Return False to skip a received frame (e.g. one this host sent)."""
        return True

    def recv(self, timeout: float) -> bytes | None:
        """Wait at most ``timeout`` [s] for one frame (socket errors such as ICMP refusals are skipped)."""
        sock = self._sock
        if sock is None:
            raise TransportError('transport is closed')
        deadline = time.monotonic() + max(0.0, timeout)
        while True:
            remaining = deadline - time.monotonic()
            try:
                ready, _, _ = select.select([sock], [], [], max(0.0, remaining))
            except (OSError, ValueError) as exc:
                raise TransportError(f'select failed: {exc}') from exc
            if ready:
                try:
                    frame, addr = sock.recvfrom(RECV_BUFFER)
                except (BlockingIOError, InterruptedError):
                    frame = None
                except ConnectionRefusedError:
                    frame = None  # UDP: the peer's port was closed (ICMP); treat as silence
                except OSError as exc:
                    raise TransportError(f'receive failed: {exc}') from exc
                if frame is not None and self._accept(frame, addr):
                    return frame
                continue  # consumed something that is not a frame for us: look again
            if remaining <= 0:
                return None

    def close(self) -> None:
        """Close the socket (idempotent)."""
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
            self._sock = None

    def fileno(self) -> int:
        """The socket's file descriptor (-1 when closed)."""
        return self._sock.fileno() if self._sock is not None else -1


class UdpTransport(_SocketTransport):
    """Frames over UDP, one frame per datagram, to one peer (emulator or bridge).

    Args:
        host, port: The peer (the emulator listens there).
        bind_host, bind_port: Local address; port 0 picks a free one.

    Raises:
        TransportError: the socket cannot be created or bound.
    """

    def __init__(self, host: str, port: int, bind_host: str = '127.0.0.1', bind_port: int = 0) -> None:
        try:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind((bind_host, bind_port))
            sock.connect((host, port))  # the kernel then delivers datagrams from this peer only
        except OSError as exc:
            raise TransportError(f'cannot open UDP {bind_host}:{bind_port} -> {host}:{port}: {exc}') from exc
        super().__init__(sock)
        self.peer = (host, port)
        self.local = sock.getsockname()

    def send(self, frame: bytes) -> None:
        """Send one frame as one datagram (a refused port is silence, not an error)."""
        if self._sock is None:
            raise TransportError('transport is closed')
        try:
            self._sock.send(frame)
        except ConnectionRefusedError:
            pass  # the previous datagram drew an ICMP "port unreachable": the peer is silent
        except OSError as exc:
            raise TransportError(f'UDP send to {self.peer} failed: {exc}') from exc

    def describe(self) -> str:
        """``udp 127.0.0.1:port -> host:port``."""
        return f'udp {self.local[0]}:{self.local[1]} -> {self.peer[0]}:{self.peer[1]}'


class RawArcnetTransport(_SocketTransport):
    """Frames on a Linux ARCNET interface: ``AF_PACKET``/``SOCK_RAW`` bound to ``(ifname, ETH_P_ARCNET)``.

    Needs ``CAP_NET_RAW``, the ``arcnet`` + ``arc_rawmode`` modules and the board driver, and **not**
    ``capmode`` (spec 1.2). Each frame sent is the 4-byte ARCNET hard header plus payload; the
    kernel's raw mode recomputes the offset byte and the board puts its own node id on the wire.
    Frames the host itself sent (``PACKET_OUTGOING``) are skipped on receive.

    Args:
        ifname: The ARCNET interface (e.g. ``arc0``).
        sock: An already-open socket to use instead (tests).

    Raises:
        TransportError: no such interface, no privilege, or the kernel lacks packet sockets.
    """

    def __init__(self, ifname: str, sock: socket.socket | None = None) -> None:
        self.ifname = ifname
        if sock is None:
            af_packet = getattr(socket, 'AF_PACKET', None)
            if af_packet is None:
                raise TransportError('AF_PACKET sockets need Linux')
            try:
                sock = socket.socket(af_packet, socket.SOCK_RAW, socket.htons(ETH_P_ARCNET))
            except PermissionError as exc:
                raise TransportError(f'raw ARCNET socket needs CAP_NET_RAW: {exc}') from exc
            except OSError as exc:
                raise TransportError(f'cannot create a packet socket: {exc}') from exc
            try:
                sock.bind((ifname, ETH_P_ARCNET))
            except OSError as exc:
                sock.close()
                raise TransportError(f'cannot bind to ARCNET interface {ifname!r}: {exc}') from exc
        super().__init__(sock)

    def _accept(self, frame: bytes, addr: object) -> bool:
        # addr = (ifname, proto, pkttype, hatype, hwaddr) for AF_PACKET sockets.
        return not (isinstance(addr, tuple) and len(addr) >= 3 and addr[2] == PACKET_OUTGOING)

    def send(self, frame: bytes) -> None:
        """Send one frame on the interface (a full transmit queue is reported as an error)."""
        if self._sock is None:
            raise TransportError('transport is closed')
        try:
            self._sock.sendto(frame, (self.ifname, ETH_P_ARCNET))
        except OSError as exc:
            raise TransportError(f'send on {self.ifname} failed: {exc}') from exc

    def describe(self) -> str:
        """``arcnet arc0``."""
        return f'arcnet {self.ifname}'
