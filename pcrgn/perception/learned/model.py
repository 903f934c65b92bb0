"""A YOLACT-style one-stage instance segmenter sized for a 2-core CPU (Bolya et al., 2019).

Backbone (a small ResNet) -> FPN (P3-P6) -> a protonet of k prototype masks at stride 4, and a
head shared over the FPN levels that predicts, per anchor, class scores, a box and k mask
coefficients. A mask is the sigmoid of the prototypes combined by an instance's coefficients,
cropped to its box. A semantic-segmentation branch on P3 helps training and is not used after.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import torch
import torch.nn.functional as F
from torch import nn

from pcrgn.perception.learned.boxes import anchors_for
from pcrgn.perception.learned.categories import SEG_CATEGORIES


@dataclass(frozen=True)
class YolactConfig:
    """The network's shape; saved with every checkpoint, so weights always load into their own shape."""

    width: int = 16
    """Channels of the first backbone stage; the later stages use 2x, 4x, 8x and 12x this."""
    fpn_channels: int = 64
    """Channels of the FPN levels, the protonet and the head."""
    num_prototypes: int = 16
    """k, the prototype masks an instance's coefficients combine."""
    input_height: int = 240
    input_width: int = 320
    num_classes: int = len(SEG_CATEGORIES)
    """Foreground classes (background is class 0 of the classifier)."""
    aspect_ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    anchor_scales: tuple[tuple[float, ...], ...] = ((12.0, 20.0), (32.0, 48.0), (72.0, 108.0), (160.0, 240.0))
    """Anchor sizes (px at a 240-px-high input, scaled with it) of P3, P4, P5 and P6."""

    def __post_init__(self):
        for name in ("width", "fpn_channels", "num_prototypes", "input_height", "input_width", "num_classes"):
            if getattr(self, name) < 1:
                raise ValueError(f"YolactConfig.{name} must be positive, got {getattr(self, name)}")
        if self.input_height % 32 or self.input_width % 32:
            if self.input_height % 16 or self.input_width % 16:
                raise ValueError(
                    f"input size {self.input_width}x{self.input_height} must divide by 16 (the FPN's P4 stride)"
                )
        if len(self.anchor_scales) != 4:
            raise ValueError("anchor_scales needs one tuple per FPN level (P3, P4, P5, P6)")

    @property
    def anchors_per_cell(self) -> int:
        return len(self.aspect_ratios) * len(self.anchor_scales[0])

    def at_input(self, height: int, width: int) -> YolactConfig:
        """The same network run at another input size with the same anchors in pixels: the weights
        of a network trained on 320x240 windows of 640x480 frames run on whole 640x480 frames."""
        factor = self.input_height / height
        scales = tuple(tuple(s * factor for s in level) for level in self.anchor_scales)
        return replace(self, input_height=height, input_width=width, anchor_scales=scales)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict) -> YolactConfig:
        values = dict(values)
        values["aspect_ratios"] = tuple(values["aspect_ratios"])
        values["anchor_scales"] = tuple(tuple(s) for s in values["anchor_scales"])
        return cls(**values)


def _conv(cin: int, cout: int, stride: int = 1, kernel: int = 3) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride, kernel // 2, bias=False), nn.BatchNorm2d(cout), nn.ReLU(inplace=True)
    )


class ResidualBlock(nn.Module):
    """ResNet's basic block (two 3x3 convolutions), with a strided 1x1 shortcut when the shape changes."""

    def __init__(self, cin: int, cout: int, stride: int = 1):
        super().__init__()
        self.body = nn.Sequential(
            _conv(cin, cout, stride), nn.Conv2d(cout, cout, 3, 1, 1, bias=False), nn.BatchNorm2d(cout)
        )
        self.shortcut = (
            nn.Identity()
            if stride == 1 and cin == cout
            else nn.Sequential(nn.Conv2d(cin, cout, 1, stride, bias=False), nn.BatchNorm2d(cout))
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.body(x) + self.shortcut(x), inplace=True)


class Backbone(nn.Module):
    """Stem (stride 2) and four stages of residual blocks (strides 4, 8, 16, 32: one block at stride 4,
    where the pixels are many, two at the others); C3-C5 out."""

    def __init__(self, width: int):
        super().__init__()
        channels = [width, 2 * width, 4 * width, 8 * width, 12 * width]
        self.channels = channels
        self.stem = _conv(3, channels[0], stride=2)
        self.stages = nn.ModuleList(
            nn.Sequential(
                ResidualBlock(channels[i], channels[i + 1], 2),
                *([ResidualBlock(channels[i + 1], channels[i + 1])] if i > 0 else []),
            )
            for i in range(4)
        )

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        outputs = []
        for stage in self.stages:
            x = stage(x)
            outputs.append(x)
        return outputs[1:]  # C3, C4, C5


class FPN(nn.Module):
    """Feature pyramid P3-P5 from C3-C5 (top-down, lateral 1x1, smoothing 3x3), P6 by a strided conv."""

    def __init__(self, in_channels: list[int], channels: int):
        super().__init__()
        self.lateral = nn.ModuleList(nn.Conv2d(c, channels, 1) for c in in_channels)
        self.smooth = nn.ModuleList(_conv(channels, channels) for _ in in_channels)
        self.down = _conv(channels, channels, stride=2)

    def forward(self, features: list[torch.Tensor]) -> list[torch.Tensor]:
        laterals = [conv(f) for conv, f in zip(self.lateral, features)]
        for i in range(len(laterals) - 2, -1, -1):
            laterals[i] = laterals[i] + F.interpolate(laterals[i + 1], size=laterals[i].shape[-2:], mode="nearest")
        levels = [conv(x) for conv, x in zip(self.smooth, laterals)]
        return levels + [self.down(levels[-1])]


class ProtoNet(nn.Module):
    """k prototype masks at stride 4 from P3: three 3x3 convs at stride 8, 2x upsampling, a 1x1 to k
    (YOLACT puts a 3x3 after the upsampling too; at stride 4 it would cost a fifth of the network)."""

    def __init__(self, channels: int, k: int):
        super().__init__()
        self.before = nn.Sequential(*(_conv(channels, channels) for _ in range(3)))
        self.after = nn.Conv2d(channels, k, 1)

    def forward(self, p3: torch.Tensor) -> torch.Tensor:
        x = F.interpolate(self.before(p3), scale_factor=2.0, mode="bilinear", align_corners=False)
        return F.relu(self.after(x))


class Head(nn.Module):
    """Shared over FPN levels: per anchor, class logits (C+1), box deltas (4), mask coefficients (k, tanh)."""

    def __init__(self, channels: int, anchors: int, classes: int, k: int):
        super().__init__()
        self.anchors, self.classes, self.k = anchors, classes, k
        self.trunk = _conv(channels, channels)
        self.cls = nn.Conv2d(channels, anchors * (classes + 1), 1)
        self.box = nn.Conv2d(channels, anchors * 4, 1)
        self.coef = nn.Conv2d(channels, anchors * k, 1)
        nn.init.constant_(self.cls.bias, 0.0)
        with torch.no_grad():  # start near "background everywhere" (focal-loss style prior), for stable training
            self.cls.bias.view(anchors, classes + 1)[:, 0] = 4.0

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x = self.trunk(x)
        b = x.shape[0]

        def flat(t: torch.Tensor, n: int) -> torch.Tensor:
            return t.permute(0, 2, 3, 1).reshape(b, -1, n)

        return flat(self.cls(x), self.classes + 1), flat(self.box(x), 4), torch.tanh(flat(self.coef(x), self.k))


class Yolact(nn.Module):
    """The segmenter; `forward` returns the raw outputs, `boxes.py`/`postprocess.py` turn them into masks."""

    def __init__(self, config: YolactConfig | None = None):
        super().__init__()
        self.config = config = config or YolactConfig()
        self.backbone = Backbone(config.width)
        self.fpn = FPN(self.backbone.channels[2:], config.fpn_channels)
        self.protonet = ProtoNet(config.fpn_channels, config.num_prototypes)
        self.head = Head(config.fpn_channels, config.anchors_per_cell, config.num_classes, config.num_prototypes)
        self.semantic = nn.Conv2d(config.fpn_channels, config.num_classes, 1)
        nn.init.constant_(self.semantic.bias, -4.6)  # a 1% prior: most pixels hold no given class
        self.register_buffer("anchors", self.anchors_at(config.input_height, config.input_width), persistent=False)

    def anchors_at(self, height: int, width: int) -> torch.Tensor:
        """(A, 4) anchors of an input of `height` x `width`, sized in pixels as at the configured input
        (a fully convolutional network runs at any size that divides by its strides)."""
        c = self.config
        scale = c.input_height / 240.0
        scales = [tuple(s * scale for s in level) for level in c.anchor_scales]
        return anchors_for(level_shapes(height, width), scales, c.aspect_ratios, (height, width))

    def forward(self, images: torch.Tensor) -> dict[str, torch.Tensor]:
        """`images` (B, 3, H, W) float in 0..1. Returns `classes` (B, A, C+1) logits, `boxes` (B, A, 4)
        deltas, `coefficients` (B, A, k), `prototypes` (B, k, H/4, W/4) and, in training, `semantic`."""
        levels = self.fpn(self.backbone(normalise(images)))
        outputs = [self.head(p) for p in levels]
        result = {
            "classes": torch.cat([o[0] for o in outputs], dim=1),
            "boxes": torch.cat([o[1] for o in outputs], dim=1),
            "coefficients": torch.cat([o[2] for o in outputs], dim=1),
            "prototypes": self.protonet(levels[0]),
        }
        if self.training:
            result["semantic"] = self.semantic(levels[0])
        return result


LEVEL_STRIDES = (8, 16, 32, 64)
"""The strides of P3-P6: each halving is a 3x3 convolution of stride 2 and padding 1 (or a 1x1 shortcut of
stride 2), which takes n to ceil(n / 2)."""


def level_shapes(height: int, width: int) -> list[tuple[int, int]]:
    """The (h, w) of P3-P6 for an input of `height` x `width`, without running the network."""
    return [(-(-height // stride), -(-width // stride)) for stride in LEVEL_STRIDES]


_MEAN = torch.tensor([0.45, 0.45, 0.45]).view(1, 3, 1, 1)
_STD = torch.tensor([0.25, 0.25, 0.25]).view(1, 3, 1, 1)


def normalise(images: torch.Tensor) -> torch.Tensor:
    return (images - _MEAN) / _STD


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
