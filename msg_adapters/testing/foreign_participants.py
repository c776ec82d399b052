"""Whether a DDS participant of some process on this machine, any program's and any user's,
is on a ROS domain: a socket bound to one of the UDP ports RTPS gives that domain.

The RTPS spec (2.5, 9.6.1.1) puts every port of a participant on domain d at
PB + DG d + offset, offset < DG: discovery multicast at d0 = 0, user multicast d2 = 1,
participant p's discovery and user unicast at d1 + PG p = 10 + 2p and d3 + PG p = 11 + 2p.
The kernel's socket tables (/proc/net/udp, udp6) list them all: also the multicast port,
which every participant binds with SO_REUSEADDR (so a test bind would succeed beside it),
and the unicast ports of a participant that discovers on localhost only (it binds no
multicast port). Off Linux there are no such tables and no domain is seen in use.
"""

from pathlib import Path

PORT_BASE = 7400  # PB
DOMAIN_GAIN = 250  # DG: the ports of one domain's participants 0-119
HIGHEST_PORT = 65535  # domain 232 keeps 136 ports (participants 0-62), 233 and above none
UDP_TABLES = (Path("/proc/net/udp"), Path("/proc/net/udp6"))


def domain_ports(domain_id: int) -> range:
    """The UDP ports a participant on `domain_id` binds."""
    first_port = PORT_BASE + DOMAIN_GAIN * domain_id
    return range(first_port, min(first_port + DOMAIN_GAIN, HIGHEST_PORT + 1))


def bound_udp_ports(tables: tuple[Path, ...] = UDP_TABLES) -> set[int]:
    """The local port of every UDP socket in this network namespace, whoever owns it."""
    ports = set()
    for table in tables:
        try:
            rows = table.read_text().splitlines()[1:]  # after the header
        except FileNotFoundError:
            continue
        # "  12: 00000000:4DC6 00000000:0000 07 ...": the local address, port in hex last.
        ports.update(int(row.split()[1].rsplit(":", 1)[1], 16) for row in rows)
    return ports


def domain_in_use(domain_id: int) -> bool:
    """Whether a socket is bound to one of the domain's ports: a participant on it (or, for
    ids whose ports lie in Linux' ephemeral range 32768-60999, ids 102-214, now and then an
    outgoing socket, which only makes a caller pass over a free id). Check before starting a
    participant of one's own there: it would count too."""
    return not bound_udp_ports().isdisjoint(domain_ports(domain_id))
