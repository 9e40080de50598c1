"""The node graph of a running system: read from the ROS graph, drawn as a picture.

:func:`capture` asks the graph (through any rclpy node on the system's domain) which nodes run and
what each publishes, subscribes and serves; :func:`draw` lays it out in columns, left to right in
the order commands flow (device, teleop, servo and solvers, driver, recorder), each topic in the
column after its first publisher, and draws publishers → topic → subscribers as arrows and each
node's services under its box.
"""

from __future__ import annotations

import dataclasses
import pathlib
from collections.abc import Sequence

from experiments import figures

#: Column of each suite node in the picture (unknown nodes go in the middle).
COLUMNS = {'omni_sim': 0, 'omni_bridge': 2, 'key_teleop': 2, 'servo': 4, 'ik_service': 4, 'computed_torque': 4,
           'driver': 6, 'recorder': 8, 'record': 8}
#: Names every rclpy node has and the picture leaves out.
BOILERPLATE = ('/rosout', '/parameter_events')
SERVICE_SUFFIXES = ('/describe_parameters', '/get_parameter_types', '/get_parameters', '/list_parameters',
                    '/set_parameters', '/set_parameters_atomically', '/get_type_description')


@dataclasses.dataclass(frozen=True)
class NodeInfo:
    """One node of the graph: its name and the names it publishes, subscribes and serves."""

    name: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]
    services: tuple[str, ...]


def capture(node, skip_prefixes: Sequence[str] = ('pa10_test', '_')) -> list[NodeInfo]:
    """The graph as ``node`` (an ``rclpy.node.Node``) sees it, without ``skip_prefixes`` nodes."""
    infos = []
    for name, ns in sorted(node.get_node_names_and_namespaces()):
        if name.startswith(tuple(skip_prefixes)):
            continue
        pubs = node.get_publisher_names_and_types_by_node(name, ns)
        subs = node.get_subscriber_names_and_types_by_node(name, ns)
        srvs = node.get_service_names_and_types_by_node(name, ns)
        infos.append(NodeInfo(
            name=name,
            publishes=tuple(sorted(t for t, _ in pubs if t not in BOILERPLATE)),
            subscribes=tuple(sorted(t for t, _ in subs if t not in BOILERPLATE)),
            services=tuple(sorted(s for s, _ in srvs if not s.endswith(SERVICE_SUFFIXES)))))
    return infos


def _layout(nodes: Sequence[NodeInfo]) -> tuple[dict[str, tuple[float, float]], dict[str, tuple[float, float]]]:
    """Positions of the nodes and of the topics (column, row)."""
    by_col: dict[int, list[str]] = {}
    for n in nodes:
        by_col.setdefault(COLUMNS.get(n.name, 5), []).append(n.name)
    node_pos = {name: (float(c), float(-3 * i)) for c, names in by_col.items() for i, name in enumerate(names)}
    first_pub: dict[str, int] = {}
    for n in sorted(nodes, key=lambda n: COLUMNS.get(n.name, 5)):
        for t in n.publishes:
            first_pub.setdefault(t, COLUMNS.get(n.name, 5) + 1)
    for n in nodes:  # subscribed but not published (yet): beside the subscriber
        for t in n.subscribes:
            first_pub.setdefault(t, COLUMNS.get(n.name, 5) - 1)
    topic_pos, rows = {}, {}
    for t in sorted(first_pub):
        c = first_pub[t]
        rows[c] = rows.get(c, 0) + 1
        topic_pos[t] = (float(c), -1.1 * (rows[c] - 1))
    return node_pos, topic_pos


def draw(nodes: Sequence[NodeInfo], path: pathlib.Path, title: str = 'Nodes and topics of the session') -> pathlib.Path:
    """Draw the graph to ``path`` (PNG)."""
    node_pos, topic_pos = _layout(nodes)
    height = max(4.0, 0.45 * max(len([p for p in topic_pos.values() if p[0] == c]) for c in range(10)) + 2)
    fig, axes = figures.new(width=13.0, height=height)
    ax = axes[0][0]
    ax.axis('off')
    ax.grid(False)
    arrow = {'arrowstyle': '-|>', 'lw': 0.7, 'alpha': 0.55, 'shrinkA': 14, 'shrinkB': 14}
    for n in nodes:
        x, y = node_pos[n.name]
        for t in n.publishes:
            ax.annotate('', topic_pos[t], (x, y), arrowprops={**arrow, 'color': figures.OURS,
                                                               'connectionstyle': 'arc3,rad=0.08'})
        for t in n.subscribes:
            ax.annotate('', (x, y), topic_pos[t], arrowprops={**arrow, 'color': figures.THESIS,
                                                               'connectionstyle': 'arc3,rad=-0.08'})
    for t, (x, y) in topic_pos.items():
        ax.text(x, y, t, ha='center', va='center', fontsize=7,
                bbox={'boxstyle': 'round,pad=0.25', 'fc': '#f4f4f4', 'ec': '0.7', 'lw': 0.6})
    for n in nodes:
        x, y = node_pos[n.name]
        services = '\n'.join(s.rsplit('/', 1)[-1] for s in n.services[:8])
        ax.text(x, y, n.name, ha='center', va='center', fontsize=10, fontweight='bold',
                bbox={'boxstyle': 'round,pad=0.5', 'fc': '#dbe9f6', 'ec': figures.OURS, 'lw': 1.2})
        if services:
            ax.text(x, y - 0.55, services, ha='center', va='top', fontsize=6.5, color='0.3', style='italic')
    xs = [p[0] for p in [*node_pos.values(), *topic_pos.values()]]
    ys = [p[1] for p in [*node_pos.values(), *topic_pos.values()]]
    ax.set_xlim(min(xs) - 0.8, max(xs) + 0.8)
    ax.set_ylim(min(ys) - 2.0, max(ys) + 0.8)
    ax.set_title(f'{title}  (blue: publishes, orange: subscribes; italics: services)')
    return figures.save(fig, path)
