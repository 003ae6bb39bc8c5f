"""Feature extractors: the default on a real photo; Places365 checkpoint loading (a written one)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from normbot.errors import PerceptionError

torch = pytest.importorskip("torch")
pytest.importorskip("cv2")

from perception.extractors import _IMAGENET_MEAN, _IMAGENET_STD, EXTRACTORS, clean_state_dict, make_extractor  # noqa: E402
from perception.sources import read_image  # noqa: E402


@pytest.fixture(scope="module")
def lite0():  # type: ignore[no-untyped-def]
    return make_extractor("efficientnet_lite0")


def test_registry_names() -> None:
    assert {"efficientnet_lite0", "vgg16_places365", "resnet18_places365"} <= set(EXTRACTORS)
    with pytest.raises(PerceptionError, match="unknown extractor"):
        make_extractor("nope")


def test_default_on_real_photo(lite0, scenes_dir) -> None:  # type: ignore[no-untyped-def]
    photo = sorted((scenes_dir / "places365_rooms" / "kitchen").glob("*.jpg"))[0]
    image = read_image(photo)
    F = lite0.embed([image, image[:120, :160]])
    assert F.shape == (2, 1280) and F.dtype == np.float32
    assert np.all(np.isfinite(F)) and F.std() > 0
    np.testing.assert_allclose(lite0.embed([image])[0], F[0], rtol=1e-4, atol=1e-5)  # deterministic
    grey = read_image(sorted((scenes_dir / "scene15_indoor" / "office").glob("*.jpg"))[0])
    assert grey.shape[2] == 3 and lite0.embed([grey]).shape == (1, 1280)


def test_default_recognises_imagenet_content(lite0, scenes_dir) -> None:  # type: ignore[no-untyped-def]
    """The weights and preprocessing are right: bathroom photos look like bathroom objects."""
    photos = sorted((scenes_dir / "places365_rooms" / "bathroom").glob("*.jpg"))[:8]
    posterior = make_extractor("efficientnet_lite0", features="posterior")  # sqrt of ImageNet's softmax
    top = posterior.embed([read_image(p) for p in photos]).argmax(1).tolist()
    # medicine chest, bathtub, shower curtain, toilet seat, washbasin, toilet tissue, soap dispenser, tub
    bathroom_classes = {648, 435, 794, 861, 896, 999, 804, 876}
    assert sum(c in bathroom_classes for c in top) >= 4, top


def test_embed_checks_input(lite0) -> None:  # type: ignore[no-untyped-def]
    assert lite0.embed([]).shape == (0, 1280)
    with pytest.raises(PerceptionError):
        lite0.embed([np.zeros((10, 10), np.uint8)])


# ResNet18's checkpoint goes the default way (exported to ONNX Runtime); VGG16's 138M weights
# are read into torch only: exporting them is the same code, and took 10 s of the suite's time
@pytest.mark.parametrize("name,dim,runtime", [("resnet18_places365", 512, None), ("vgg16_places365", 4096, "torch")])
def test_places365_checkpoint_loading(tmp_path, name: str, dim: int, runtime: str | None) -> None:
    from perception.arch import VGG16, ResNet18

    torch.manual_seed(0)
    net = (ResNet18() if name.startswith("resnet") else VGG16()).eval()
    nested = {"epoch": 90, "arch": name, "state_dict": {f"module.{k}": v for k, v in net.state_dict().items()}}
    path = tmp_path / f"{name}.pth.tar"
    torch.save(nested, path)
    ext = make_extractor(name, weights=str(path), runtime=runtime, cache=runtime is None)
    assert ext.dimension == dim and ext.runtime == (runtime or "onnx")
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (240, 320, 3), dtype=np.uint8) for _ in range(2)]
    F = ext.embed(frames)
    assert F.shape == (2, dim) and np.all(np.isfinite(F))
    with torch.inference_mode():  # same as the original network's features
        x = torch.from_numpy(np.stack([ext.prepare(f) for f in frames])).permute(0, 3, 1, 2).float()
        mean = torch.tensor(_IMAGENET_MEAN).view(1, 3, 1, 1)
        std = torch.tensor(_IMAGENET_STD).view(1, 3, 1, 1)
        ref = net.pooled((x - mean) / std).numpy()
    np.testing.assert_allclose(F, ref, rtol=1e-3, atol=1e-3)


def test_places365_needs_weights_and_right_checkpoint(tmp_path) -> None:
    with pytest.raises(PerceptionError, match="--weights"):
        make_extractor("resnet18_places365")
    with pytest.raises(PerceptionError, match="not found"):
        make_extractor("resnet18_places365", weights=str(tmp_path / "none.pth"))
    wrong = tmp_path / "wrong.pth"
    torch.save({"state_dict": {"conv1.weight": torch.zeros(3)}}, wrong)
    with pytest.raises(PerceptionError, match="lacks"):
        make_extractor("resnet18_places365", weights=str(wrong))
    assert clean_state_dict({"state_dict": {"module.module.a": 1}}) == {"a": 1}


def test_import_perception_is_light() -> None:
    code = "import sys, perception, perception.cbclpr, perception.sources; print('torch' in sys.modules, 'cv2' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]


def test_activations_are_what_pooled_averages() -> None:
    """EfficientNetLite.activations (for bench/perception_ceiling.py, instead of the network's
    private layers): one map per block, and a head map whose global average is `pooled`."""
    from perception.arch import LITE0_STAGES, EfficientNetLite

    torch.manual_seed(0)
    net = EfficientNetLite(0).eval()
    x = torch.randn(2, 3, 64, 64)
    with torch.inference_mode():
        maps, head = net.activations(x)
        pooled = net.pooled(x)
    assert len(maps) == sum(s[0] for s in LITE0_STAGES) and head.shape[:2] == (2, 1280)
    torch.testing.assert_close(head.mean((2, 3)), pooled)
