"""The simulated Pepper's chest tablet: an `ALTabletService` that records what it is asked to show.

NAOqi 2.5's ALTabletService opens web pages on the tablet with `showWebview(url)` (True when it
shows it) and closes them with `hideWebview()`; `loadUrl(url)` changes the page. This one shows
nothing: it records each call (sim-pepper prints them, `NormbotSim.getLog` serves them) and keeps
the page it would show (`getCurrentUrl`, empty while hidden), so a test can open that address itself.
"""

from __future__ import annotations

from .naoqi_services import CallRecorder, qi


class ALTabletService:
    def __init__(self, rec: CallRecorder) -> None:
        self._rec, self._url, self._shown = rec, "", False

    @qi.bind(qi.Bool, (qi.String,))
    def showWebview(self, url: str) -> bool:
        self._rec.add("ALTabletService", "showWebview", url=url)
        self._url, self._shown = url, True
        return True

    @qi.bind(qi.Bool, ())
    def hideWebview(self) -> bool:
        self._rec.add("ALTabletService", "hideWebview")
        self._shown = False
        return True

    @qi.bind(qi.Bool, (qi.String,))
    def loadUrl(self, url: str) -> bool:
        self._rec.add("ALTabletService", "loadUrl", url=url)
        self._url = url
        return True

    @qi.bind(qi.String, ())
    def getCurrentUrl(self) -> str:
        """The page on the tablet now ("" while none is shown)."""
        return self._url if self._shown else ""
