"""The grasp network's weights on disk (the checked format of `pcrgn.weights_format`)."""

from __future__ import annotations

from pathlib import Path

from pcrgn.grasp.learned.model import GraspNetConfig, GraspNetwork
from pcrgn.weights_format import check_manifest as _check_manifest
from pcrgn.weights_format import load_payload, load_state, save_payload, write_manifest

FORMAT = "pcrgn-graspnet-v1"
SHIPPED = Path(__file__).parent / "shipped" / "grasp_detector.pt"
REBUILD = "see BENCHMARKS.md, 'Learned grasp detector', for the commands that rebuild it (labels, collect, train)"


def save_weights(path: Path, network: GraspNetwork, info: dict | None = None) -> None:
    """Write `network`'s weights and shape in the checked format."""
    payload = {"format": FORMAT, "config": network.config.to_dict(), "state_dict": network.state_dict()}
    save_payload(path, {**payload, "info": info or {}})


def check_manifest(path: Path) -> dict:
    """The manifest beside `path` ({} when there is none); WeightsError when the file does not match it."""
    return _check_manifest(path, "grasp detector", REBUILD)


def load_weights(path: Path | None = None) -> tuple[GraspNetwork, dict]:
    """The network (in eval mode) and its info from `path` (default: the shipped weights)."""
    path = Path(path) if path is not None else SHIPPED
    payload = load_payload(path, FORMAT, "grasp detector", REBUILD)
    network = GraspNetwork(GraspNetConfig.from_dict(payload["config"]))
    load_state(network, payload, path, REBUILD)
    return network.eval(), payload["info"]


def ship(weights: Path, extra: dict | None = None, target: Path = SHIPPED) -> Path:
    """Copy checked weights into the package (default: the shipped file) with their manifest."""
    network, info = load_weights(weights)
    save_weights(target, network, info)
    write_manifest(target, extra)
    return target
