"""The qi transport to a Pepper: one session, every NAOqi call through `QiLink.call`.

A call is waited for at most a timeout (a Wi-Fi link that died leaves the socket open and would
answer nothing, ever): no answer by then makes the link dead, a RobotConnectionError, and every
later call fails at once without being sent. qi's RuntimeError becomes a RobotConnectionError
when the link is gone (the behaviour loop then saves everything and says so), or a RobotError
naming the service and method otherwise. Connecting: NAOqi 2.5 listens on tcp://IP:9559; 2.9 (the
Android tablet) refuses that and takes tcps://IP:9503 with a user and a password, sent by a
client authenticator. `qi` is imported in `open()`, so this module imports without it.
"""

from __future__ import annotations

import time
from typing import Any, Callable
from urllib.parse import urlparse

from normbot.errors import RobotConnectionError, RobotError

from .pepper_codec import HELP_CONNECT, import_qi

#: Seconds a NAOqi call (and the connection) may take before the link counts as dead, unless told.
QI_TIMEOUT_S = 10.0
#: How long an error that speaks of the connection waits for the qi session to say it is down.
LINK_SETTLE_S = 0.3
#: Words in a qi error message that may mean the transport, not the call, failed.
CONNECTION_WORDS = ("not connected", "disconnected", "connect error", "socket", "connection",
                    "session closed", "broken pipe")


class Authenticator:
    """libqi's client authenticator for NAOqi 2.9: the user and password as its first message."""

    def __init__(self, user: str, password: str) -> None:
        self.user, self.password = user, password

    def initialAuthData(self) -> dict[str, str]:  # noqa: N802 - libqi's name
        return {"user": self.user, "token": self.password}

    def _processAuth(self, data: Any) -> dict[str, str]:  # noqa: N802 - libqi's name
        return {}


class AuthenticatorFactory:
    def __init__(self, user: str, password: str) -> None:
        self.user, self.password = user, password

    def newAuthenticator(self) -> Authenticator:  # noqa: N802 - libqi's name
        return Authenticator(self.user, self.password)

    def authVersionMajor(self) -> int:  # noqa: N802 - libqi's name
        return 1

    def authVersionMinor(self) -> int:  # noqa: N802 - libqi's name
        return 0


def naoqi_29_help(url: str) -> str:
    """What a user of NAOqi 2.9 should do instead of `url`."""
    host = urlparse(url).hostname or "ROBOT"
    return (f"If this Pepper runs NAOqi 2.9 (the Android tablet), it refuses tcp:// on port 9559: "
            f"connect with --qi-url tcps://{host}:9503 --qi-user nao (the password is asked); "
            "normbot is tested on NAOqi 2.5")


def open_session(url: str, connect_timeout_s: float, user: str | None = None,
                 password: str | None = None) -> Any:
    """A connected qi.Session to `url`; RobotConnectionError saying what to check."""
    qi = import_qi()
    scheme = urlparse(url).scheme
    if scheme not in ("tcp", "tcps"):
        raise RobotConnectionError(f"cannot connect to Pepper at {url}: use tcp://IP:9559 (NAOqi 2.5) "
                                   "or tcps://IP:9503 with --qi-user (NAOqi 2.9)")
    session = qi.Session()
    if scheme == "tcps":
        if not user or password is None:
            raise RobotConnectionError(f"{url} is NAOqi 2.9's secure port, which takes a user and a "
                                       "password: pass --qi-user (nao on most robots); the password "
                                       "is asked, or read from NORMBOT_QI_PASSWORD")
        session.setClientAuthenticatorFactory(AuthenticatorFactory(user, password))
    try:
        session.connect(url, _async=True).value(int(connect_timeout_s * 1000))
    except RuntimeError as exc:
        reason = str(exc).strip().splitlines()[0].rstrip(".") if str(exc).strip() else type(exc).__name__
        if "timeout" in reason.lower():
            reason = f"no answer within {connect_timeout_s:g} s"
        session.close()
        advice = HELP_CONNECT
        if scheme == "tcp" and "refused" in reason.lower():
            advice = f"{HELP_CONNECT} {naoqi_29_help(url)}."
        elif scheme == "tcps":
            advice = ("Check the address (NAOqi 2.9 listens on port 9503), the user and the password "
                      "(the robot's, as in its web page), and that the robot is on the network.")
        raise RobotConnectionError(f"cannot connect to Pepper at {url}: {reason}. {advice}") from exc
    return session


class QiLink:
    """One qi session to the robot at `url`: `open`, `call`, `wait`, `close`, and the dead-link
    state (`dead`: why the link is dead, or None). Nothing is contacted until `open()`."""

    def __init__(self, url: str, *, connect_timeout_s: float = QI_TIMEOUT_S,
                 call_timeout_s: float = QI_TIMEOUT_S, user: str | None = None,
                 password: str | None = None) -> None:
        self.url = url
        self.connect_timeout_s = float(connect_timeout_s)
        #: Seconds any NAOqi call may take before the link counts as dead (plus the call's own time).
        self.call_timeout_s = float(call_timeout_s)
        self._user, self._password = user, password
        self._session: Any = None
        self._services: dict[str, Any] = {}
        self._dead: str | None = None

    def open(self) -> None:
        """Connect (tcp:// for NAOqi 2.5; tcps:// with a user and password for 2.9)."""
        self._session = open_session(self.url, self.connect_timeout_s, self._user, self._password)
        self._services = {}
        self._dead = None

    @property
    def is_open(self) -> bool:
        """True from `open` until `close` (the link may have died meanwhile: see `connected`)."""
        return self._session is not None

    @property
    def connected(self) -> bool:
        """True while the qi session is up."""
        return self._dead is None and self._session is not None and bool(self._session.isConnected())

    @property
    def dead(self) -> str | None:
        """Why the link is dead (a call went unanswered), or None."""
        return self._dead

    def guard(self, context: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        """Call `fn`; qi's RuntimeError becomes RobotConnectionError (link lost) or RobotError."""
        try:
            return fn(*args, **kwargs)
        except RuntimeError as exc:
            raise self.error(context, exc) from exc

    def error(self, context: str, exc: BaseException) -> RobotError:
        """The error `exc` (raised by qi during `context`) means: the link lost, or the call failed."""
        text = str(exc).strip().splitlines()[0].rstrip(".") if str(exc).strip() else type(exc).__name__
        lost = self._dead is not None or self._session is None or not self._session.isConnected()
        if not lost and any(word in text.lower() for word in CONNECTION_WORDS):
            # the words alone do not make a lost link (a service's own error may say "socket"):
            # the session must be down too; qi marks it so within moments of the transport dying
            deadline = time.monotonic() + LINK_SETTLE_S
            while not lost and time.monotonic() < deadline:
                time.sleep(0.02)
                lost = not self._session.isConnected()
        if lost:
            return RobotConnectionError(
                f"lost the connection to Pepper at {self.url} during {context}: {text}. "
                "Check that the robot (or `normbot sim-pepper`) is still running and on the "
                "network; the session can be resumed once it is back.")
        return RobotError(f"{context} failed on Pepper at {self.url}: {text}")

    def service(self, name: str) -> Any:
        """The proxy of NAOqi service `name` (asked for once per session)."""
        if self._session is None:
            raise RobotError("PepperRobot is not connected: call setup() first")
        proxy = self._services.get(name)
        if proxy is None:
            context = f"session.service({name!r})"
            self.check_alive(context)
            future = self.guard(context, self._session.service, name, _async=True)
            proxy = self.wait(future, context, self.call_timeout_s)
            self._services[name] = proxy
        return proxy

    def call(self, service: str, method: str, *args: Any, async_: bool = False,
             timeout_s: float | None = None) -> Any:
        """`service.method(*args)` over qi (a qi.Future when `async_`), errors converted.

        The answer is waited for at most `timeout_s` (default `call_timeout_s`): none by then
        means the link is dead, a RobotConnectionError, and every later call fails at once.
        """
        proxy = self.service(service)
        try:
            fn = getattr(proxy, method)
        except AttributeError as exc:
            raise RobotError(f"{service} on {self.url} has no method {method!r} "
                             "(is this NAOqi 2.5?)") from exc
        context = f"{service}.{method}"
        self.check_alive(context)
        future = self.guard(context, fn, *args, _async=True)
        if async_:
            return future
        return self.wait(future, context, self.call_timeout_s if timeout_s is None else timeout_s)

    def wait(self, future: Any, context: str, timeout_s: float | None = None) -> Any:
        """The value of a qi.Future within `timeout_s` (default `call_timeout_s`); none by then:
        the link is dead."""
        timeout_s = self.call_timeout_s if timeout_s is None else timeout_s
        try:
            return future.value(int(max(timeout_s, 0.001) * 1000))
        except RuntimeError as exc:
            if future.isFinished():
                raise self.error(context, exc) from exc
            self._dead = (f"Pepper at {self.url} did not answer {context} within {timeout_s:g} s: "
                          "the link is dead (Wi-Fi dropped?)")
            try:
                future.cancel()
            except RuntimeError:
                pass
            raise RobotConnectionError(f"{self._dead}. Check the robot's network, then run again: "
                                       "the session resumes where it stopped.") from exc

    def check_alive(self, context: str) -> None:
        """RobotConnectionError, `context` not sent, once the link is dead."""
        if self._dead is not None:
            raise RobotConnectionError(f"{self._dead}; {context} was not sent")

    def connect_signal(self, key: str, subscriber: Any, callback: Callable[[Any], None]) -> Any:
        """Connect `callback` to an ALMemory subscriber's signal (for event `key`); its link id."""
        context = f"{key}.signal.connect"
        return self.wait(self.guard(context, subscriber.signal.connect, callback, _async=True), context)

    def disconnect_signal(self, key: str, subscriber: Any, link: Any) -> None:
        """Disconnect what `connect_signal` connected."""
        context = f"{key}.signal.disconnect"
        self.wait(self.guard(context, subscriber.signal.disconnect, link, _async=True), context)

    def close(self) -> None:
        """Close the session (safe twice)."""
        session, self._session = self._session, None
        self._services = {}
        if session is not None:
            session.close()
