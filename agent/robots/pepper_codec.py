"""What the Pepper client and its helpers share, none of it needing a session: NAOqi's constants,
the qi import, and NAOqi's data decoded (camera images as ALImage, recognised words)."""

from __future__ import annotations

import ipaddress
import os
from typing import Any, Sequence

import numpy as np

from normbot.errors import RobotError

#: ALVideoDevice colour spaces (NAOqi 2.5).
K_RGB = 11
K_BGR = 13
K_YUV = 0  # one luminance layer

DEFAULT_QI_URL = "tcp://127.0.0.1:9559"

#: ALVideoDevice constants (NAOqi 2.5): top camera, kQVGA (320x240), kRGBColorSpace.
TOP_CAMERA = 0
K_QVGA = 1
RESOLUTIONS = {0: (160, 120), 1: (320, 240), 2: (640, 480), 3: (1280, 960)}
#: The name normbot subscribes the camera under (NAOqi hands out NAME_0 .. NAME_5).
CAMERA_NAME = "normbot"
#: The robot's head as the tablet sees it (NAOqi 2.5: the tablet's internal link to the head).
ROBOT_FROM_TABLET = "198.18.0.1"

#: Below this charge (percent) ALBattery raises BatteryLowDetected (and normbot's check says so).
LOW_BATTERY = 20
#: The ALMemory key of the power hatch (1: open). From field notes on Pepper 2.5 (docs/pepper.md).
HATCH_KEY = "Device/SubDeviceList/Platform/ILS/Sensor/Value"
#: The ALMemory key ALBattery raises when the charger is plugged in (True) or out.
PLUGGED_KEY = "BatteryPowerPluggedChanged"

#: What to check when Pepper cannot be reached.
HELP_CONNECT = ("Check that the robot is switched on and reachable at that address (NAOqi 2.5 "
                "listens on port 9559; `ping` the robot's IP, which Pepper says when you press "
                "its chest button), or start a simulated Pepper with `normbot sim-pepper` and "
                "pass the URL it prints with --qi-url.")


def import_qi() -> Any:
    """Import libqi's Python bindings, quieting its console log unless NORMBOT_QI_LOG is set."""
    try:
        import qi
    except ImportError as exc:
        raise RobotError("the pepper robot needs libqi's Python bindings: pip install 'qi>=3.1' "
                         "(or pip install 'normbot[pepper]')") from exc
    if not os.environ.get("NORMBOT_QI_LOG"):
        qi.logging.setLevel(qi.logging.ERROR)
    return qi


def decode_alimage(image: Sequence[Any]) -> np.ndarray:
    """An NAOqi ALImage [width, height, layers, colorspace, ts_s, ts_us, bytes, camera, ...] as RGB.

    The pixel buffer may come as bytes, bytearray, a latin-1 str (older bindings) or a list of ints.
    """
    if image is None or len(image) < 7:
        raise RobotError(f"ALVideoDevice returned no image (got {type(image).__name__})")
    width, height, layers, colorspace = (int(v) for v in image[:4])
    data = image[6]
    if isinstance(data, str):
        data = data.encode("latin-1")
    buf = np.frombuffer(bytes(data), dtype=np.uint8)
    if buf.size != width * height * layers:
        raise RobotError(f"ALImage of {width}x{height}x{layers} carries {buf.size} bytes, "
                         f"expected {width * height * layers}")
    pixels = buf.reshape(height, width, layers)
    if layers == 1:
        return np.ascontiguousarray(np.repeat(pixels, 3, axis=2))
    if layers != 3:
        raise RobotError(f"cannot decode an ALImage with {layers} layers")
    if colorspace == K_BGR:
        pixels = pixels[:, :, ::-1]
    elif colorspace != K_RGB:
        raise RobotError(f"cannot decode an ALImage in colorspace {colorspace} (use 11 = RGB)")
    return np.ascontiguousarray(pixels)


def is_loopback(host: str) -> bool:
    """`host` is a loopback name or address (this machine only)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


#: The least confidence a spoken answer is taken at. ALSpeechRecognition's confidence is "an
#: estimate of the probability that this phrase is indeed what has been pronounced" (2-8
#: overview): 0.5 takes a word only when the engine holds it more likely said than not.
MIN_CONFIDENCE = 0.5


def heard_answer(value: Any, vocabulary: Sequence[str], min_confidence: float = MIN_CONFIDENCE
                 ) -> tuple[str | None, str | None]:
    """(the answer, None) when the best hypothesis of a WordRecognized value is a word of
    `vocabulary` (as set for this question) with confidence >= `min_confidence`; else (None,
    what was heard and why it was not taken). With word spotting off the engine "expects one
    of the words, nothing more, nothing less", so an answer outside the list comes back as its
    nearest word at a low confidence; while ALDialog runs, other grammars' phrases come too."""
    words = {" ".join(w.lower().split()): w for w in vocabulary}
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        return None, f"an empty hearing ({value!r})"
    best: tuple[float, str] | None = None
    for i in range(0, len(value) - 1, 2):
        word, conf = value[i], value[i + 1]
        if isinstance(word, str) and isinstance(conf, (int, float)) and (best is None or conf > best[0]):
            best = (float(conf), " ".join(w for w in word.split() if not (w.startswith("<") and w.endswith(">"))))
    if best is None:
        return None, f"no phrase in {value!r}"
    conf, word = best
    key = " ".join(word.lower().split())
    if key not in words:
        return None, f"{word!r} is not one of {', '.join(map(repr, vocabulary))}"
    if conf < min_confidence:
        return None, f"{word!r} at confidence {conf:.2f}, under {min_confidence:g}"
    return words[key], None


def best_word(value: Any, min_confidence: float) -> str | None:
    """The best word of a WordRecognized value [word, confidence, word, confidence, ...]."""
    if not isinstance(value, (list, tuple)) or len(value) < 2:
        return None
    best: tuple[float, str] | None = None
    for i in range(0, len(value) - 1, 2):
        word, conf = value[i], value[i + 1]
        if not isinstance(word, str) or not isinstance(conf, (int, float)):
            continue
        word = " ".join(w for w in word.split() if not (w.startswith("<") and w.endswith(">")))
        if word and conf >= min_confidence and (best is None or conf > best[0]):
            best = (float(conf), word)
    return best[1] if best else None
