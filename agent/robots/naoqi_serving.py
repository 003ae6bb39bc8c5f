"""How the simulated Pepper serves its NAOqi services over qi: the qi import, `CallRecorder`
(every call recorded and counted, and `freeze_after`: a dead Wi-Fi link) and `@served` (each
call through the recorder's gate). The bottom of the simulator: its service modules import it,
it imports none of them."""

from __future__ import annotations

import functools
import inspect
import threading
import time
from typing import Any, Callable

from .pepper_codec import import_qi

qi = import_qi()  # the service classes below need qi.bind at definition time

class _Sig:
    """A raw qi signature for qi.bind (qi.Struct cannot build one in this qi version)."""

    def __init__(self, signature: str) -> None:
        self.signature = signature

    def __str__(self) -> str:
        return self.signature


#: width, height, layers, colorspace, ts_sec, ts_usec, pixels, camera, left, top, right, bottom
ALIMAGE = _Sig("(iiiiiiriffff)")


class CallRecorder:
    """What the simulated robot was asked to do, thread-safe, with an optional listener.

    It also counts every NAOqi call served (`calls`, "Service.method" in order; NormbotSim's own
    are not counted) and, once `freeze_after` of them were answered, blocks every later call until
    `thaw` is set (SimPepperServer.stop): the client sees an open socket that answers nothing.
    """

    def __init__(self, on_record: Callable[[dict[str, Any]], None] | None,
                 freeze_after: int | None = None) -> None:
        self.entries: list[dict[str, Any]] = []
        self.on_record = on_record
        self.lock = threading.Lock()
        self.calls: list[str] = []
        self.freeze_after = freeze_after
        self.frozen = False
        self.thaw = threading.Event()

    def gate(self, call: str) -> None:
        """Count `call`; past `freeze_after` calls, hold it until the server stops."""
        with self.lock:
            if not call.startswith("NormbotSim."):
                self.calls.append(call)
            first = (self.freeze_after is not None and not self.frozen
                     and len(self.calls) > self.freeze_after)
            self.frozen = self.frozen or first
            frozen = self.frozen
        if first:
            self.add("NormbotSim", "frozen", after=self.freeze_after, held=call)
        if frozen:
            self.thaw.wait()
            raise RuntimeError("sim-pepper stopped while frozen")

    def add(self, service: str, method: str, **args: Any) -> None:
        entry = {"t": time.time(), "service": service, "method": method, "args": _plain(args)}
        with self.lock:
            entry["n"] = len(self.calls)  # NAOqi calls served so far (freeze_after counts them)
            self.entries.append(entry)
        if self.on_record is not None:
            self.on_record(entry)


def served(cls: type) -> type:
    """Pass every served method of a service class through its recorder's gate (`self._rec`)."""
    for name, fn in list(vars(cls).items()):
        if (name.startswith("_") or not inspect.isfunction(fn)
                or getattr(fn, "__qi_signature__", None) == "DONOTBIND"):
            continue
        setattr(cls, name, _gated(f"{cls.__name__}.{name}", fn))
    return cls


def _gated(call: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(fn)  # keeps qi.bind's signature attributes
    def gated(self: Any, *args: Any) -> Any:
        self._rec.gate(call)
        return fn(self, *args)
    return gated


def _plain(value: Any) -> Any:
    """Arguments as JSON-able values (qi gives lists, tuples, numbers and strings)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return round(value, 6)  # qi sends float32: 0.3 arrives as 0.30000001192...
    if isinstance(value, (bool, int, str)) or value is None:
        return value
    return repr(value)
