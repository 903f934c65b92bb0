"""`LearnedSegmenter`: the trained network behind the `Segmenter` interface, on torch or ONNX Runtime.

A frame at the agent's resolution is block-averaged down to the network's input, the network
runs, and the masks are assembled at the frame's own resolution (the prototypes are upsampled,
not the binary masks, so edges stay smooth). The weights can name the inputs per camera, one or
two passes: a full-resolution pass and a half-resolution one, each detection taken from the pass
that sees it best (`postprocess.merge_scales`). With `flip`, the network also runs on the
mirrored frame and the two views' detections are merged (`postprocess.merge_mirrored`):
test-time augmentation, twice the network time for a higher mask AP. ONNX Runtime can run the
float graph or its 8-bit one (`quantize.py`). A two-pass camera runs its coarse pass first and
its fine pass only on the window around the objects the coarse pass sees (`window.py`); a close
look's `candidates` runs the fine pass on the whole frame. A
verifier beside the weights (`verifier.py`) reads every object detection again in a
full-resolution crop and rescores or relabels it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch

from pcrgn.geometry.frame import Frame
from pcrgn.perception.learned.categories import SEG_CATEGORIES
from pcrgn.perception.learned.image import downsample_rgb
from pcrgn.perception.learned.model import Yolact
from pcrgn.perception.learned.postprocess import (
    Instances,
    PostprocessConfig,
    Selection,
    detect,
    empty_instances,
    merge_mirrored,
    merge_scales,
    mirrored,
    small_objects,
)
from pcrgn.perception.learned.quantize import int8_path
from pcrgn.perception.learned.segmenter_weights import SHIPPED, WeightsError, check_manifest, load_weights
from pcrgn.perception.learned.verifier import VERIFIER_FILE, Fusion, Verifier, check_pairing, load_verifier, reread
from pcrgn.perception.learned.window import (
    Window,
    WindowConfig,
    enclosing,
    mirrored_window,
    object_window,
    placed,
)
from pcrgn.perception.segmenter import Detection, Segmenter
from pcrgn.threads import torch_threads
from pcrgn.weights_format import read_manifest

BACKENDS = ("auto", "torch", "onnxruntime", "onnxruntime-int8")
OUTPUTS = ("classes", "boxes", "coefficients", "prototypes")
POSTPROCESS_THREADS = 1
"""Torch threads for everything but the network (post-processing, the verifier): small tensor
operations, which a second thread slows down here (and a second thread would spin beside ONNX
Runtime's)."""


def graph_path(weights: Path, backend: str) -> Path:
    """The ONNX graph an ONNX Runtime backend (onnxruntime or onnxruntime-int8) runs for `weights`."""
    return int8_path(weights) if backend == "onnxruntime-int8" else Path(weights).with_suffix(".onnx")


def export_onnx(model: Yolact, path: Path) -> Path:
    """Write the network's raw outputs as an ONNX graph, traced at its configured input; the image
    height and width stay free (the network is fully convolutional), so one graph serves every
    camera's input size."""
    c = model.config
    model.eval()
    dummy = torch.zeros(1, 3, c.input_height, c.input_width)
    path = Path(path)
    free = {"images": {2: "height", 3: "width"}, "prototypes": {2: "proto_height", 3: "proto_width"}}
    free.update({name: {1: "anchors"} for name in ("classes", "boxes", "coefficients")})
    torch.onnx.export(
        model,
        (dummy,),
        str(path),
        input_names=["images"],
        output_names=list(OUTPUTS),
        dynamic_axes=free,
        dynamo=False,
        opset_version=17,
    )
    return path


class _TorchBackend:
    def __init__(self, model: Yolact, threads: int):
        self.model, self.threads = model.eval(), threads

    def __call__(self, images: np.ndarray) -> dict[str, torch.Tensor]:
        with torch_threads(self.threads), torch.no_grad():
            return self.model(torch.from_numpy(images))


class _OnnxBackend:
    def __init__(self, path: Path, threads: int):
        import onnxruntime

        check_manifest(path)
        self.path = path
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        try:
            self.session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        except Exception as error:
            raise WeightsError(f"ONNX graph {path} cannot be loaded ({type(error).__name__}: {error})") from None
        self.fixed_size = tuple(self.session.get_inputs()[0].shape[2:])
        """(height, width) of a graph traced without free image sizes; () when they are free."""
        if not all(isinstance(side, int) for side in self.fixed_size):
            self.fixed_size = ()

    def __call__(self, images: np.ndarray) -> dict[str, torch.Tensor]:
        outputs = self.session.run(list(OUTPUTS), {"images": images})
        return {name: torch.from_numpy(value) for name, value in zip(OUTPUTS, outputs)}


# ----- what `LearnedSegmenter.__init__` builds, one job each ------------------------------------
def resolved_backend(backend: str, weights: Path) -> str:
    """The backend to run: `backend` itself, or for auto the one `pcrgn seg export` chose for
    `weights`, else ONNX Runtime where an ONNX graph sits beside them, else torch."""
    if backend != "auto":
        return backend
    measured = read_manifest(weights).get("backend")  # `load_weights` checked the file against it
    return measured or ("onnxruntime" if graph_path(weights, "onnxruntime").is_file() else "torch")


def network_runner(model: Yolact, weights: Path, backend: str, threads: int) -> _TorchBackend | _OnnxBackend:
    """What runs the network on `threads` CPU threads: the model itself, or the ONNX graph of
    `weights` for an ONNX Runtime backend (WeightsError where it has not been exported)."""
    if backend == "torch":
        return _TorchBackend(model, threads)
    onnx_path = graph_path(weights, backend)
    if not onnx_path.is_file():
        option = " --int8" if backend == "onnxruntime-int8" else ""
        raise WeightsError(f"no ONNX graph {onnx_path.name} beside {weights}: run `pcrgn seg export{option}`")
    return _OnnxBackend(onnx_path, threads)


def camera_inputs(
    named: dict[str, list[tuple[int, int]]], runner: _TorchBackend | _OnnxBackend
) -> dict[str, tuple[tuple[int, int], ...]]:
    """The network inputs (height, width) named per camera, checked: one or two a camera, and
    each of them the size an ONNX graph traced at a fixed size takes."""
    inputs = {camera: tuple((int(h), int(w)) for h, w in sizes) for camera, sizes in named.items()}
    if any(not 1 <= len(sizes) <= 2 for sizes in inputs.values()):
        raise ValueError(f"a camera takes one or two network inputs, got {inputs}")
    fixed = getattr(runner, "fixed_size", ())
    if fixed and any(size != fixed for sizes in inputs.values() for size in sizes):
        raise WeightsError(
            f"ONNX graph {runner.path} takes {fixed[1]}x{fixed[0]} images only, and these weights name other "
            "inputs for some cameras: export it again with `pcrgn seg export`"
        )
    return inputs


def paired_verifier(verifier: Path | bool, weights: Path) -> tuple[Verifier | None, Fusion]:
    """The second look and its fusion: for True the `verifier.pt` beside `weights` where there is
    one, else the file `verifier`, or none for False; WeightsError where a verifier was shipped for
    other weights (`check_pairing`)."""
    if verifier is True:
        beside = weights.with_name(VERIFIER_FILE)
        chosen = beside if beside.is_file() else None
    else:
        chosen = verifier or None
    if chosen is None:
        return None, Fusion()
    check_pairing(Path(chosen), weights)
    model, info = load_verifier(Path(chosen))
    return model, Fusion(**info.get("fusion", {}))


def variant_name(flip: bool, verified: bool, fine_window: WindowConfig | None) -> str:
    """`learned`, with `+flip`, `-no-verifier` and `-whole-frame` for the settings off the default."""
    flipped = "+flip" if flip else ""
    return "learned" + flipped + ("" if verified else "-no-verifier") + ("-whole-frame" if fine_window is None else "")


def runtime_postprocess(info: dict, fusion: Fusion) -> PostprocessConfig:
    """`PostprocessConfig`'s thresholds at the runtime bar: the verifier's fusion's, else the one the
    weights record (`pcrgn seg export --score-threshold`), else its own default."""
    bar = info.get("score_threshold") if fusion.score_threshold is None else fusion.score_threshold
    return PostprocessConfig() if bar is None else PostprocessConfig(score_threshold=float(bar))


@dataclass(frozen=True)
class _Pass:
    """One network pass over a frame."""

    size: tuple[int, int]
    """The network's input (height, width)."""
    outputs: list[dict[str, torch.Tensor]]
    """The network's outputs for the image and, with `flip`, for its mirror image; none where the
    pass had nothing to look at."""
    window: Window | None = None
    """The frame's pixels the pass saw; None for the whole frame."""


class LearnedSegmenter(Segmenter):
    """The YOLACT-style segmenter trained by `pcrgn seg train`; needs no ground truth."""

    name = "learned"
    needs_ground_truth = False

    def __init__(
        self,
        weights: Path | None = None,
        backend: str = "auto",
        postprocess: PostprocessConfig | None = None,
        threads: int = 1,
        flip: bool = False,
        inputs: dict[str, list[tuple[int, int]]] | None = None,
        verifier: Path | bool = True,
        fine_window: WindowConfig | None = WindowConfig(),
    ):
        """`weights`: a weights file (default: the shipped one). `backend`: torch, onnxruntime, or
        onnxruntime-int8 (the 8-bit graph of `pcrgn seg export --int8`), or auto (the one `pcrgn seg
        export` chose for these weights, else ONNX Runtime when an ONNX graph sits beside them).
        `postprocess`: the detections' thresholds; by default `PostprocessConfig`'s, at the runtime
        bar of the verifier's fusion, else the one the weights record (`pcrgn seg export
        --score-threshold`), else 0.3. `threads`: CPU threads for the network (1 leaves the other
        core to the simulator; the rest runs on `POSTPROCESS_THREADS`). `flip`: merge the
        detections of the frame and of its mirror image. `inputs`: for a camera, the network's
        inputs (height, width), one or two (a fine pass, then a coarse one); by default the weights'
        own (`pcrgn seg export --camera-inputs`), and the configured input for any camera not named.
        `verifier`: the second look (`verifier.py`) at every object detection: True for the
        `verifier.pt` beside the weights where there is one, a verifier file, or False for none.
        `fine_window`: where a two-pass camera's fine pass looks, drawn from its coarse pass
        (`window.py`); None for the whole frame."""
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; known: {', '.join(BACKENDS)}")
        self.weights = Path(weights) if weights is not None else SHIPPED
        self.model, self.info = load_weights(self.weights)
        self.backend = resolved_backend(backend, self.weights)
        self._run = network_runner(self.model, self.weights, self.backend, threads)
        self.inputs = camera_inputs(self.info.get("inputs", {}) if inputs is None else inputs, self._run)
        """The network's inputs per camera, where they are not the configured one."""
        self.verifier, self.fusion = paired_verifier(verifier, self.weights)
        self.flip = flip
        self.fine_window = fine_window
        self.name = variant_name(flip, self.verifier is not None, fine_window)
        """As the registry names it (`perception/registry.py`): what a results file records."""
        self.postprocess = runtime_postprocess(self.info, self.fusion) if postprocess is None else postprocess
        self._anchors = {self.input_size: self.model.anchors}
        self.seconds: list[float] = []
        """Wall time of each `detect` or `candidates` call (network and post-processing)."""
        self._last: tuple[np.ndarray, list[_Pass]] | None = None
        """The last frame's image and its passes: `detect` and `candidates` on one frame run the
        network once a view (and `candidates` the fine pass once more where `detect`'s saw a
        window)."""

    @property
    def input_size(self) -> tuple[int, int]:
        """The configured input (height, width): the head camera's and any camera's not named."""
        return self.model.config.input_height, self.model.config.input_width

    def inputs_for(self, camera: str) -> tuple[tuple[int, int], ...]:
        """The network's inputs (height, width) for `camera`'s frames, the fine pass first."""
        return self.inputs.get(camera, (self.input_size,))

    def outputs(self, rgb: np.ndarray, camera: str = "head") -> dict[str, torch.Tensor]:
        """The network's raw outputs for an (H, W, 3) uint8 image from `camera` whose size is a whole
        multiple of that camera's (first) input (block-averaged down to it)."""
        return self._run(self.network_input(rgb, self.inputs_for(camera)[0]))

    def network_input(self, rgb: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """(1, 3, h, w) float32 in [0, 1]: the image block-averaged down to the input `size`."""
        h, w = size
        factor = rgb.shape[1] // w
        if factor < 1 or rgb.shape[0] != h * factor or rgb.shape[1] != w * factor:
            raise ValueError(
                f"image {rgb.shape[1]}x{rgb.shape[0]} is not a whole multiple of the segmenter's input {w}x{h}"
            )
        small = downsample_rgb(rgb, factor)
        return np.ascontiguousarray(small.transpose(2, 0, 1)[None], dtype=np.float32) / 255.0

    def instances(self, rgb: np.ndarray, camera: str = "head") -> Instances:
        """Detections in an image as `outputs` takes it; masks and boxes at the image's own resolution."""
        with torch_threads(POSTPROCESS_THREADS):
            self._last = (rgb, self._outputs(rgb, camera))
            return self._instances(rgb, self._last[1], self.postprocess)

    @property
    def last_fine_window(self) -> Window | None:
        """The frame's pixels the fine pass of the last frame saw: None for the whole frame, an
        empty window where the coarse pass found nothing for it to look at."""
        if self._last is None:
            raise RuntimeError("no frame has been segmented yet")
        return self._last[1][0].window

    def _outputs(self, rgb: np.ndarray, camera: str, whole_frame: bool = False) -> list[_Pass]:
        """The camera's passes over the image, the fine one first; a two-pass camera's coarse pass
        runs first, to draw the fine pass's window (with `whole_frame`, none is drawn)."""
        sizes = self.inputs_for(camera)
        if len(sizes) == 1 or self.fine_window is None or whole_frame:
            return [self._look(rgb, size) for size in sizes]
        coarse = self._look(rgb, sizes[1])
        fine_size = sizes[0]
        anchors = self._anchors_at(coarse.size)
        windows = [object_window(outputs, anchors, fine_size, self.fine_window) for outputs in coarse.outputs]
        if self.flip:  # the mirror image's window mirrored back: a frame and its mirror image get mirrored windows
            windows[1] = mirrored_window(windows[1], fine_size[1])
        window = enclosing(windows)
        if window is None:
            return [_Pass(fine_size, [], (0, 0, 0, 0)), coarse]
        factor = rgb.shape[1] // fine_size[1]
        return [self._look(rgb, fine_size, tuple(side * factor for side in window)), coarse]

    def _look(self, rgb: np.ndarray, size: tuple[int, int], window: Window | None = None) -> _Pass:
        """The network's pass over the image at the input `size`, or over its `window` at that scale."""
        if window is not None:
            y0, y1, x0, x1 = window
            factor = rgb.shape[1] // size[1]
            rgb, size = rgb[y0:y1, x0:x1], ((y1 - y0) // factor, (x1 - x0) // factor)
        image = self.network_input(rgb, size)
        views = [image, np.ascontiguousarray(image[..., ::-1])] if self.flip else [image]  # block means commute
        return _Pass(size, [self._run(view) for view in views], window)

    def _anchors_at(self, size: tuple[int, int]) -> torch.Tensor:
        if size not in self._anchors:
            self._anchors[size] = self.model.anchors_at(*size)
        return self._anchors[size]

    def _instances(self, rgb: np.ndarray, passes: list[_Pass], config: PostprocessConfig) -> Instances:
        """The detections of `rgb` from its passes' outputs; with a verifier, those down to
        `Fusion.prefilter` of the bar read again and kept from the bar on."""
        bar = config.score_threshold
        if self.verifier is not None:
            config = replace(config, score_threshold=bar * self.fusion.prefilter)
        size = rgb.shape[:2]
        if len(passes) == 1:
            found = self._pass_instances(passes[0], size, config)
        else:  # only the masks `merge_scales` keeps are made (the merge itself selects them with `flip`)

            def small(boxes: np.ndarray, classes: np.ndarray) -> np.ndarray:
                return small_objects(boxes, classes, size[1])

            fine = self._pass_instances(passes[0], size, config, small)
            coarse = self._pass_instances(passes[1], size, config, lambda boxes, classes: ~small(boxes, classes))
            found = merge_scales(fine, coarse, config)
        return found if self.verifier is None else reread(self.verifier, rgb, found, self.fusion, bar)

    def _pass_instances(
        self, one: _Pass, size: tuple[int, int], config: PostprocessConfig, keep: Selection | None = None
    ) -> Instances:
        """One pass's detections, masks at the frame's `size`; `keep` as `postprocess.detect`'s."""
        if not one.outputs:
            return empty_instances(size)
        seen = size if one.window is None else (one.window[1] - one.window[0], one.window[3] - one.window[2])
        anchors = self._anchors_at(one.size)
        if not self.flip:
            found = detect(one.outputs[0], anchors, seen, config, keep)[0]
        else:
            # Each view down to half the threshold: a weaker partner would add under a quarter of it.
            view_config = replace(config, score_threshold=config.score_threshold / 2)
            direct = detect(one.outputs[0], anchors, seen, view_config)[0]
            mirror = mirrored(detect(one.outputs[1], anchors, seen, view_config)[0])
            found = merge_mirrored(direct, mirror, config)
        return found if one.window is None else placed(found, one.window, size)

    def detect(self, frame: Frame) -> list[Detection]:
        return self._detections(frame, self.postprocess)

    def candidates(self, frame: Frame, min_score: float) -> list[Detection]:
        """`Segmenter.candidates`; a two-pass camera's fine pass looks at the whole frame here, not
        at the coarse pass's window: these checks decide (a close look confirms or rejects a
        target), and inside the window the network can score an object it holds lower than over
        the whole frame (`window.py`)."""
        return self._detections(frame, replace(self.postprocess, score_threshold=min_score), whole_frame=True)

    def _detections(self, frame: Frame, postprocess: PostprocessConfig, whole_frame: bool = False) -> list[Detection]:
        started = time.perf_counter()
        with torch_threads(POSTPROCESS_THREADS):
            if self._last is None or self._last[0] is not frame.rgb:
                self._last = (frame.rgb, self._outputs(frame.rgb, frame.camera, whole_frame))
            elif whole_frame and self._last[1][0].window is not None:  # `detect`'s window: the fine pass again
                fine = self._look(frame.rgb, self.inputs_for(frame.camera)[0])
                self._last = (frame.rgb, [fine, *self._last[1][1:]])
            found = self._instances(frame.rgb, self._last[1], postprocess)
        self.seconds.append(time.perf_counter() - started)
        return [
            Detection(SEG_CATEGORIES[int(c)], m, float(s)) for c, s, m in zip(found.classes, found.scores, found.masks)
        ]
