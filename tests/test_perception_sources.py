"""Frame sources: image folders, videos, the pan sweep; unreadable files."""

from __future__ import annotations

import numpy as np
import pytest

from normbot.errors import PerceptionError
from perception.sources import SOURCES, ImageFolderSource, PanSource, VideoSource, head_yaw
from perception.types import FrameSource

cv2 = pytest.importorskip("cv2")


def write_image(path, value: int, grey: bool = False) -> None:  # type: ignore[no-untyped-def]
    img = np.full((48, 64) if grey else (48, 64, 3), value, np.uint8)
    assert cv2.imwrite(str(path), img)


def test_registry_and_protocol(tmp_path) -> None:  # type: ignore[no-untyped-def]
    assert set(SOURCES) == {"folder", "video", "webcam", "pan"}
    assert isinstance(ImageFolderSource(tmp_path), FrameSource)


def test_image_folder_order_rgb_and_grey(tmp_path) -> None:  # type: ignore[no-untyped-def]
    b = np.zeros((8, 8, 3), np.uint8)
    b[..., 0] = 255  # blue in OpenCV's BGR
    cv2.imwrite(str(tmp_path / "a.png"), b)
    write_image(tmp_path / "b.png", 100, grey=True)
    (tmp_path / "notes.txt").write_text("not an image")
    frames = list(ImageFolderSource(tmp_path).frames())
    assert [f.origin.rsplit("/", 1)[-1] for f in frames] == ["a.png", "b.png"]
    assert frames[0].image[0, 0].tolist() == [0, 0, 255]  # RGB now
    assert frames[1].image.shape == (48, 64, 3) and frames[1].image.dtype == np.uint8
    assert [f.t for f in frames] == [0.0, 1.0]


def test_unreadable_file_error_or_skip(tmp_path) -> None:  # type: ignore[no-untyped-def]
    write_image(tmp_path / "a.jpg", 10)
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8 definitely not a jpeg")
    with pytest.raises(PerceptionError, match="broken.jpg"):
        list(ImageFolderSource(tmp_path).frames())
    with pytest.warns(UserWarning, match="broken.jpg"):
        frames = list(ImageFolderSource(tmp_path, skip_unreadable=True).frames())
    assert len(frames) == 1
    with pytest.raises(PerceptionError, match="not a folder"):
        list(ImageFolderSource(tmp_path / "missing").frames())


def test_video_subsampling(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (64, 48))
    assert writer.isOpened()
    for i in range(30):  # 3 s at 10 fps
        writer.write(np.full((48, 64, 3), i * 8, np.uint8))
    writer.release()
    all_frames = list(VideoSource(path).frames())
    assert len(all_frames) == 30
    two = list(VideoSource(path, fps=2.0).frames())
    assert len(two) == 6
    assert [round(f.t, 2) for f in two] == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert two[0].image.shape == (48, 64, 3)
    with pytest.raises(PerceptionError, match="not found"):
        list(VideoSource(tmp_path / "none.avi").frames())
    (tmp_path / "bad.avi").write_bytes(b"garbage")
    with pytest.raises(PerceptionError, match="bad.avi"):
        list(VideoSource(tmp_path / "bad.avi").frames())


def test_pan_sweep_size_count_order(tmp_path) -> None:  # type: ignore[no-untyped-def]
    photos = []
    for i, v in enumerate([50, 150, 250]):
        p = tmp_path / f"p{i}.png"
        write_image(p, v)
        photos.append(p)
    src = PanSource(photos, duration_s=20.0, fps=2.0, size=(320, 240))
    frames = list(src.frames())
    assert len(frames) == 40
    assert all(f.image.shape == (240, 320, 3) and f.image.dtype == np.uint8 for f in frames)
    assert [f.t for f in frames[:3]] == [0.0, 0.5, 1.0]
    seq = [int(f.image[0, 0, 0]) for f in frames]
    # centre photo first, then the left one, then across to the right one
    assert seq[0] == 150 and seq[-1] == 250
    first_left = seq.index(50)
    first_right = seq.index(250)
    assert 0 < first_left < first_right
    assert 150 in seq[first_left:first_right]  # passes the centre again on its way right
    plan = src.plan()
    boxes = {v.box[2:] for v in plan}
    assert len(boxes) > 3  # the view zooms
    assert PanSource(photos, seed=1).plan() != plan  # the seed jitters the views
    assert len(list(PanSource(photos, fps=1.0, size=(160, 120)).frames())) == 20


def test_pan_yaw_path() -> None:
    assert head_yaw(0.0) == 0.0 and head_yaw(0.25) == -1.0 and head_yaw(1.0) == pytest.approx(1.0)


def test_pan_accepts_grey_arrays_and_rejects_nothing() -> None:
    grey = np.full((60, 80), 7, np.uint8)
    frames = list(PanSource([grey], duration_s=2.0, fps=2.0, size=(32, 24)).frames())
    assert len(frames) == 4 and frames[0].image.shape == (24, 32, 3)
    with pytest.raises(PerceptionError):
        list(PanSource([]).frames())


def test_webcam_missing_is_a_clear_error() -> None:
    from perception.sources import WebcamSource

    src = WebcamSource(97, fps=2.0, duration_s=1.0)
    assert src.name == "webcam:97"
    with pytest.raises(PerceptionError, match="camera 97"):
        list(src.frames())
