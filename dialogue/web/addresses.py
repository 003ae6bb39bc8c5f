"""Which addresses are this machine's: the loopback, the wildcard, those a phone or Pepper's
tablet can open the page at (for the page's address, page_server.py, and the Host check, guard.py).
No packet is sent by any of them."""

from __future__ import annotations

import ipaddress
import socket


def is_loopback(host: str) -> bool:
    """True for 127.0.0.0/8, ::1 and localhost: addresses only this machine can reach."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def is_wildcard(host: str) -> bool:
    """True for 0.0.0.0 and :: (every address of this machine)."""
    return host.strip("[]") in ("0.0.0.0", "::", "")


#: Any address off this machine's networks: the route to it is the default route (nothing is sent).
DEFAULT_ROUTE_PROBE = "192.0.2.1"


def local_addresses() -> list[str]:
    """This machine's IPv4 addresses other than the loopback (for the addresses printed when
    serving on 0.0.0.0): the one on the default route first, then those its host name resolves
    to. Both are needed: Debian maps the host name to 127.0.1.1, so the name alone often gives
    none a phone could open. No packet is sent."""
    found: list[str] = []
    routed = address_towards(DEFAULT_ROUTE_PROBE)
    if routed is not None:
        found.append(routed)
    try:
        named = {info[4][0] for info in socket.getaddrinfo(socket.gethostname(), None, socket.AF_INET)}
    except (socket.gaierror, UnicodeError):
        named = set()
    found += sorted(named - set(found))
    return [a for a in found if not is_loopback(a) and not is_wildcard(a)]


def address_towards(peer: str) -> str | None:
    """The address of this machine on the network that reaches `peer` (the robot), or None.

    A UDP socket is "connected" to it: the kernel picks the route and the source address;
    nothing is sent."""
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect((peer, 9))
            return probe.getsockname()[0]
    except OSError:
        return None
