"""Pepper's chest tablet: the simulated `ALTabletService` (the robot's side, which keeps
normbot's page on a real or simulated tablet, is pepper_tablet.TabletWatch).

NAOqi 2.5's ALTabletService opens web pages on the tablet with `showWebview(url)` and closes them
with `hideWebview()`; `loadUrl(url)` changes the page. The tablet is an Android device of its
own: it reaches the robot's head at 198.18.0.1 over an internal link, and everything else
through its own Wi-Fi (getWifiStatus, enableWifi, disableWifi). A page it cannot reach (a
loopback address, the tablet's own; an address off its Wi-Fi network, `networks`; anything but
198.18.0.1 while its Wi-Fi is off) is shown as a blank page, and showWebview still returns True
(`strict`); a page it can reach is loaded: the simulated tablet fetches it (so a served page
sees it report in). The tablet sleeps (`sleep()`: the screen off, the page gone until shown
again) and an activity can take the screen (`take_over()`). This one shows nothing: it records
each call (sim-pepper prints them, `NormbotSim.getLog` serves them) and keeps the page it would
show (`getCurrentUrl`, empty while hidden), so a test can open that address itself.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from typing import Sequence
from urllib.parse import urlparse

from .naoqi_serving import CallRecorder, qi, served
from .pepper_codec import ROBOT_FROM_TABLET


def local_networks() -> list[ipaddress.IPv4Network]:
    """This machine's IPv4 networks (each address as a /24): where a tablet on its Wi-Fi would be."""
    found: set[str] = set()
    try:
        found.update(a for a in socket.gethostbyname_ex(socket.gethostname())[2])
    except OSError:
        pass
    try:  # the address of the default route (no packet is sent)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            probe.connect(("10.255.255.255", 1))
            found.add(probe.getsockname()[0])
    except OSError:
        pass
    nets = {ipaddress.ip_network(f"{a}/24", strict=False) for a in found
            if not ipaddress.ip_address(a).is_loopback}
    return sorted(nets)  # type: ignore[arg-type]


@served
class ALTabletService:
    def __init__(self, rec: CallRecorder, *, strict: bool = True, wifi: bool = True,
                 networks: Sequence[ipaddress.IPv4Network] | None = None) -> None:
        self._rec, self._url, self._shown = rec, "", False
        self._strict, self._wifi = strict, wifi
        self._networks = list(local_networks() if networks is None else networks)

    @qi.bind(qi.Bool, (qi.String,))
    def showWebview(self, url: str) -> bool:
        self._rec.add("ALTabletService", "showWebview", url=url)
        self._url, self._shown = url, True
        why = self._unreachable(url)
        if why is not None:  # a blank page, and True all the same
            self._rec.add("ALTabletService", "pageNotShown", url=url, why=why)
            return True
        threading.Thread(target=self._load, args=(url,), daemon=True).start()
        return True

    @qi.nobind
    def _load(self, url: str) -> None:
        """The tablet's browser loads the page (the page reports in to whoever serves it)."""
        import urllib.request

        try:
            with urllib.request.urlopen(url, timeout=5) as response:  # noqa: S310 - a test's page
                response.read(1)
        except OSError as exc:
            self._rec.add("NormbotSim", "tabletPageLoadError", url=url, error=str(exc))  # not a call

    @qi.nobind
    def sleep(self) -> None:
        """The tablet goes to sleep: its screen off, the page gone until shown again."""
        self._shown = False
        self._rec.add("ALTabletService", "asleep")

    @qi.nobind
    def take_over(self, activity: str = "an activity") -> None:
        """An activity (Autonomous Life's, an app) takes the screen from the web view."""
        self._shown = False
        self._rec.add("ALTabletService", "takenOver", by=activity)

    def wakeUp(self) -> None:
        self._rec.add("ALTabletService", "wakeUp")

    @qi.bind(qi.Bool, ())
    def hideWebview(self) -> bool:
        self._rec.add("ALTabletService", "hideWebview")
        self._shown = False
        return True

    @qi.bind(qi.Bool, (qi.String,))
    def loadUrl(self, url: str) -> bool:
        self._rec.add("ALTabletService", "loadUrl", url=url)
        if self._unreachable(url) is not None:
            return False
        self._url = url
        return True

    @qi.bind(qi.String, ())
    def getCurrentUrl(self) -> str:
        """The page on the tablet now ("" while none is shown)."""
        return self._url if self._shown else ""

    @qi.bind(qi.String, ())
    def getWifiStatus(self) -> str:
        """"CONNECTED" or "DISCONNECTED" (NAOqi also says "IDLE" and "SCANNING")."""
        return "CONNECTED" if self._wifi else "DISCONNECTED"

    def enableWifi(self) -> None:
        self._wifi = True
        self._rec.add("ALTabletService", "enableWifi")

    def disableWifi(self) -> None:
        self._wifi = False
        self._rec.add("ALTabletService", "disableWifi")

    @qi.nobind
    def _unreachable(self, url: str) -> str | None:
        """Why the tablet cannot open `url`, or None."""
        if not self._strict:
            return None
        host = urlparse(url).hostname
        if not host:
            return "the address has no host"
        try:
            ip = ipaddress.ip_address(host)
        except ValueError:
            try:
                ip = ipaddress.ip_address(socket.gethostbyname(host))
            except OSError:
                return f"the tablet cannot resolve {host}"
        if ip == ipaddress.ip_address(ROBOT_FROM_TABLET):
            return None
        if not self._wifi:
            return "the tablet's Wi-Fi is off"
        if ip.is_loopback:
            return f"{host} is the tablet's own loopback, not this computer"
        if not any(ip in net for net in self._networks):
            nets = ", ".join(str(n) for n in self._networks) or "none"
            return f"{ip} is not on the tablet's Wi-Fi network ({nets})"
        return None
