"""The agent artifact: an SB3 policy's weights in safetensors beside a checked ``agent.json``.

An agent artifact is a directory with

- ``policy.safetensors``: every tensor of the policy's ``state_dict`` (actor, critics, target
  networks and the observation layer's buffers), float32;
- ``agent.json``: format name and version, the algorithm and profile, the policy's architecture
  as plain JSON (layer widths, activation and features-extractor names from fixed lists, the
  observation and action spaces' bounds), the weights file's name, size and sha256, and the
  training record (arguments, learning curve, yardstick figures).

:func:`load_agent` checks the JSON and the weights (size and checksum before parsing, then every
tensor's name, shape and dtype against the rebuilt network, values finite) and rebuilds the SB3
model from them. Nothing is unpickled on this path: the JSON names classes only from the lists
below, and safetensors holds arrays only.

SB3's own ``model.zip`` holds cloudpickled Python objects, and loading one runs whatever code
they carry. Format version 1 of this artifact shipped such a zip; it is refused. A zip that you
trust (one you trained yourself, say with RL Zoo) is converted by
:func:`import_sb3_zip_executing_its_code`, whose name says what it does.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from planner.agents.policy import algorithm_class
from planner.io import (
    atomic_directory,
    dumps,
    read_document,
    read_listed_file,
    reading_artifact,
    sha256_hex,
)

__all__ = [
    "AGENT_FORMAT",
    "AGENT_FORMAT_VERSION",
    "META_FILE",
    "WEIGHTS_FILE",
    "agent_metadata",
    "import_sb3_zip_executing_its_code",
    "load_agent",
    "save_agent",
]

AGENT_FORMAT = "lc-planner/sb3-agent"
AGENT_FORMAT_VERSION = 2
WEIGHTS_FILE = "policy.safetensors"
META_FILE = "agent.json"
LEGACY_MODEL_FILE = "model.zip"  # format version 1: refused (module notes)

MAX_WEIGHTS_BYTES = 64 * 2**20
"""Largest weights file read (64 MiB; a shipped agent's is ~0.2 MB): checked before reading."""

MAX_LAYER_WIDTH = 4096
MAX_LAYERS = 16

_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")
_EXTRACTORS = ("ObservationAffine", "FlattenExtractor")
_NET_ARCH_KEYS = {"sac": ("pi", "qf"), "td3": ("pi", "qf"), "ppo": ("pi", "vf")}
_BOOL_KWARGS = ("share_features_extractor", "ortho_init", "squash_output", "normalize_images")
_FLOAT_KWARGS = ("log_std_init",)


# --------------------------------------------------------------------------- architecture


def _architecture_of(model: Any) -> dict[str, Any]:
    """The JSON description of ``model``'s policy that :func:`_rebuild` needs, or a
    ``ValueError`` naming what this format cannot describe."""
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from planner.agents.policy import ObservationAffine

    kwargs = dict(getattr(model, "policy_kwargs", None) or {})
    extractor = kwargs.pop("features_extractor_class", FlattenExtractor)
    if extractor is ObservationAffine:
        features = {"class": "ObservationAffine", **kwargs.pop("features_extractor_kwargs", {})}
    elif extractor is FlattenExtractor:
        features = {"class": "FlattenExtractor"}
        kwargs.pop("features_extractor_kwargs", None)
    else:
        raise ValueError(f"features extractor {extractor!r} is not one of {_EXTRACTORS}")
    import torch as th

    activation = kwargs.pop("activation_fn", None)
    if activation is None:
        activation = th.nn.Tanh if model.__class__.__name__ == "PPO" else th.nn.ReLU
    if not (isinstance(activation, type) and activation.__name__ in _ACTIVATIONS):
        raise ValueError(f"activation {activation!r} is not one of {_ACTIVATIONS}")
    # The optimiser is not part of the policy's function: inference does not need it.
    kwargs.pop("optimizer_class", None)
    kwargs.pop("optimizer_kwargs", None)
    arch: dict[str, Any] = {
        "net_arch": kwargs.pop("net_arch", None),
        "activation": activation.__name__,
        "features_extractor": features,
        "n_critics": kwargs.pop("n_critics", None),
    }
    for key in (*_BOOL_KWARGS, *_FLOAT_KWARGS):
        if key in kwargs:
            arch[key] = kwargs.pop(key)
    if kwargs:
        raise ValueError(f"policy_kwargs {sorted(kwargs)} cannot be stored in an agent artifact")
    if getattr(model, "use_sde", False):
        raise ValueError("agents with state-dependent exploration (use_sde) are not supported")
    arch["observation_space"] = _box_of(model.observation_space, (3,))
    arch["action_space"] = _box_of(model.action_space, (1,))
    return {k: v for k, v in arch.items() if v is not None}


def _box_of(space: Any, shape: tuple[int, ...]) -> dict[str, list[float]]:
    import gymnasium as gym

    if not isinstance(space, gym.spaces.Box) or space.shape != shape:
        raise ValueError(f"an agent's space must be a Box of shape {shape}, got {space!r}")
    return {"low": [float(v) for v in space.low], "high": [float(v) for v in space.high]}


def _checked_architecture(algo: str, arch: Any) -> dict[str, Any]:
    """``arch`` from ``agent.json`` checked field by field (types, names from the fixed lists,
    sizes within bounds); a ``ValueError`` names the first bad field."""
    if not isinstance(arch, dict):
        raise ValueError(f"architecture must be an object, got {type(arch).__name__}")
    known = {"net_arch", "activation", "features_extractor", "n_critics", "observation_space",
             "action_space", *_BOOL_KWARGS, *_FLOAT_KWARGS}  # fmt: skip
    unknown = sorted(set(arch) - known)
    if unknown:
        raise ValueError(f"architecture has unknown fields {unknown}")
    out: dict[str, Any] = {}
    net = arch.get("net_arch", None)
    if isinstance(net, dict):
        keys = _NET_ARCH_KEYS[algo]
        if sorted(net) != sorted(keys):
            raise ValueError(f"architecture.net_arch must have the keys {keys}, got {sorted(net)}")
        out["net_arch"] = {k: _widths(f"architecture.net_arch.{k}", net[k]) for k in keys}
    elif net is not None:
        out["net_arch"] = _widths("architecture.net_arch", net)
    activation = arch.get("activation")
    if activation not in _ACTIVATIONS:
        raise ValueError(
            f"architecture.activation must be one of {_ACTIVATIONS}, got {activation!r}"
        )
    out["activation"] = activation
    features = arch.get("features_extractor")
    if not isinstance(features, dict) or features.get("class") not in _EXTRACTORS:
        raise ValueError(
            f"architecture.features_extractor must name one of {_EXTRACTORS}, got {features!r}"
        )
    if features["class"] == "ObservationAffine":
        from planner.agents.policy import OBSERVATION_MODES

        if set(features) != {"class", "mode"} or features["mode"] not in OBSERVATION_MODES:
            raise ValueError(
                "architecture.features_extractor: ObservationAffine takes one field, mode, one of "
                f"{OBSERVATION_MODES}; got {features!r}"
            )
    elif set(features) != {"class"}:
        raise ValueError(
            f"architecture.features_extractor: FlattenExtractor takes no fields, got {features!r}"
        )
    out["features_extractor"] = dict(features)
    if "n_critics" in arch:
        n = arch["n_critics"]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 10:
            raise ValueError(f"architecture.n_critics must be an integer in [1, 10], got {n!r}")
        out["n_critics"] = n
    for key in _BOOL_KWARGS:
        if key in arch:
            if not isinstance(arch[key], bool):
                raise ValueError(f"architecture.{key} must be true or false, got {arch[key]!r}")
            out[key] = arch[key]
    for key in _FLOAT_KWARGS:
        if key in arch:
            v = arch[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"architecture.{key} must be a finite number, got {v!r}")
            out[key] = float(v)
    for name, shape in (("observation_space", 3), ("action_space", 1)):
        out[name] = _checked_box(f"architecture.{name}", arch.get(name), shape)
    return out


def _widths(name: str, value: Any) -> list[int]:
    if not isinstance(value, list) or len(value) > MAX_LAYERS:
        raise ValueError(f"{name} must be a list of at most {MAX_LAYERS} widths, got {value!r}")
    for w in value:
        if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= MAX_LAYER_WIDTH:
            raise ValueError(
                f"{name} widths must be integers in [1, {MAX_LAYER_WIDTH}], got {value!r}"
            )
    return list(value)


def _checked_box(name: str, box: Any, size: int) -> dict[str, list[float]]:
    if not isinstance(box, dict) or set(box) != {"low", "high"}:
        raise ValueError(f"{name} must be an object with low and high, got {box!r}")
    for end in ("low", "high"):
        v = box[end]
        if (not isinstance(v, list) or len(v) != size
                or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):  # fmt: skip
            raise ValueError(f"{name}.{end} must be a list of {size} numbers, got {v!r}")
    low, high = np.array(box["low"], float), np.array(box["high"], float)
    if not (np.isfinite(low).all() and np.isfinite(high).all() and (low < high).all()):
        raise ValueError(f"{name} bounds must be finite with low < high, got {box!r}")
    return {"low": low.tolist(), "high": high.tolist()}


def _rebuild(algo: str, arch: dict[str, Any]) -> Any:
    """A fresh SB3 model of ``algo`` with the checked architecture ``arch`` (random weights)."""
    import gymnasium as gym
    import torch as th

    from planner.agents.policy import ObservationAffine

    class _Spaces(gym.Env):
        """Only the spaces: SB3 builds a model from an environment, which is never stepped."""

        observation_space = gym.spaces.Box(
            np.array(arch["observation_space"]["low"], np.float32),
            np.array(arch["observation_space"]["high"], np.float32),
        )
        action_space = gym.spaces.Box(
            np.array(arch["action_space"]["low"], np.float32),
            np.array(arch["action_space"]["high"], np.float32),
        )

    features = arch["features_extractor"]
    policy_kwargs: dict[str, Any] = {"activation_fn": getattr(th.nn, arch["activation"])}
    if "net_arch" in arch:
        policy_kwargs["net_arch"] = arch["net_arch"]
    if features["class"] == "ObservationAffine":
        policy_kwargs["features_extractor_class"] = ObservationAffine
        policy_kwargs["features_extractor_kwargs"] = {"mode": features["mode"]}
    for key in ("n_critics", *_BOOL_KWARGS, *_FLOAT_KWARGS):
        if key in arch:
            policy_kwargs[key] = arch[key]
    extra: dict[str, Any] = {"n_steps": 8, "batch_size": 8} if algo == "ppo" else {"buffer_size": 1}
    return algorithm_class(algo)(
        "MlpPolicy", _Spaces(), policy_kwargs=policy_kwargs, device="cpu", **extra
    )  # no seed: SB3 would reseed the caller's global random generators


# --------------------------------------------------------------------------- save and load


def save_agent(model: Any, path: str | os.PathLike[str], metadata: dict[str, Any]) -> None:
    """Write ``model``'s policy weights and its metadata to directory ``path`` atomically.

    ``metadata`` must hold ``algo`` and ``profile``; it is stored under ``agent.json``. Raises
    ``ValueError`` (before writing anything) for a policy this format cannot describe.
    """
    from safetensors.numpy import save as st_save

    for key in ("algo", "profile"):
        if key not in metadata:
            raise ValueError(f"metadata lacks {key!r}")
    algorithm_class(metadata["algo"])
    arch = _architecture_of(model)
    # np.array, not ascontiguousarray, which makes 0-d buffers (the layer's clip) 1-d.
    tensors = {
        k: np.array(v.detach().cpu().numpy(), order="C")
        for k, v in model.policy.state_dict().items()
    }
    blob = st_save(tensors)
    with atomic_directory(path) as tmp:
        (tmp / WEIGHTS_FILE).write_bytes(blob)
        meta = {
            "format": AGENT_FORMAT,
            "format_version": AGENT_FORMAT_VERSION,
            "algo": metadata["algo"],
            "profile": metadata["profile"],
            "architecture": arch,
            "weights": {"file": WEIGHTS_FILE, "size": len(blob), "sha256": sha256_hex(blob)},
            "metadata": metadata,
        }
        (tmp / META_FILE).write_text(dumps(meta), encoding="utf-8")


def _agent_dir(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_file() and p.name in (META_FILE, WEIGHTS_FILE, LEGACY_MODEL_FILE):
        p = p.parent
    if not p.exists():
        raise ValueError(f"path: no agent artifact at {str(p)!r}")
    if not (p / META_FILE).is_file():
        raise ValueError(f"{str(p)!r} is not an agent artifact: {META_FILE} is missing")
    return p


def _read_meta(p: Path) -> dict[str, Any]:
    meta_path = p / META_FILE
    try:
        return read_document(meta_path, AGENT_FORMAT, AGENT_FORMAT_VERSION)
    except ValueError as exc:
        if "format version 1 " not in str(exc):
            raise
        raise ValueError(
            f"{meta_path}: format version 1 stores SB3's pickled model.zip, which is never loaded "
            "implicitly (unpickling runs code from the file). If you trust it, convert it with "
            "planner.agents.import_sb3_zip_executing_its_code"
        ) from None


def _read_weights(p: Path, meta: dict[str, Any]) -> dict[str, np.ndarray]:
    from safetensors.numpy import load as st_load

    entry = meta["weights"]
    if not isinstance(entry.get("size"), int):
        raise ValueError(
            f"weights.size must be an integer number of bytes, got {entry.get('size')!r}"
        )
    data = read_listed_file(p, entry, "weights", max_bytes=MAX_WEIGHTS_BYTES)
    try:
        return st_load(data)
    except Exception as exc:  # safetensors raises its own error types for a malformed header
        raise ValueError(
            f"{p / entry['file']}: not a safetensors file ({type(exc).__name__}: {exc})"
        ) from None


def agent_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The checked ``agent.json`` of the artifact at ``path`` (a directory or a file in it),
    with ``path`` added: the architecture is valid and the weights file's size and checksum
    match."""
    p = _agent_dir(path)
    meta = _read_meta(p)
    with reading_artifact(p / META_FILE):
        algorithm_class(meta["algo"])
        meta["architecture"] = _checked_architecture(meta["algo"], meta["architecture"])
        _read_weights(p, meta)
    meta["path"] = str(p)
    return meta


def load_agent(path: str | os.PathLike[str]) -> Any:
    """Load the agent artifact at ``path`` (on CPU), after checking it; nothing is unpickled.

    The result is a Stable-Baselines3 model (``SAC``, ``TD3`` or ``PPO``, see
    :mod:`planner.agents.policy`) whose ``predict(observation, state=None, episode_start=None,
    deterministic=True)`` takes raw ``LaneChange-v0`` observations, with ``plan`` and
    ``plan_batch`` like a planner. It is rebuilt from the stored architecture and weights for
    prediction: its training state is not stored (SB3's default hyperparameters, a fresh
    optimiser, a one-transition replay buffer), so to train further, build a model as
    :func:`planner.agents.train` does and load ``model.policy.state_dict()`` into it.
    """
    import torch as th

    p = _agent_dir(path)
    meta = _read_meta(p)
    meta_path = p / META_FILE
    with reading_artifact(meta_path):
        algo = meta["algo"]
        algorithm_class(algo)
        arch = _checked_architecture(algo, meta["architecture"])
        tensors = _read_weights(p, meta)
        model = _rebuild(algo, arch)
        expected = model.policy.state_dict()
        if sorted(tensors) != sorted(expected):
            missing, extra = (
                sorted(set(expected) - set(tensors)),
                sorted(set(tensors) - set(expected)),
            )
            raise ValueError(
                f"weights do not fit the architecture (missing {missing[:5]}, unexpected {extra[:5]})"
            )
        for name, want in expected.items():
            got, dtype = tensors[name], want.detach().numpy().dtype
            if got.dtype != dtype or tuple(got.shape) != tuple(want.shape):
                raise ValueError(
                    f"weights: tensor {name!r} is {got.dtype} {tuple(got.shape)}, the architecture "
                    f"needs {dtype} {tuple(want.shape)}"
                )
            if name.endswith("features_extractor.clip"):  # ObservationAffine: > 0, inf = none
                if not (got > 0).all():
                    raise ValueError(f"weights: tensor {name!r} must be > 0, got {got.tolist()}")
            elif not np.isfinite(got).all():
                raise ValueError(f"weights: tensor {name!r} holds NaN or inf")
        model.policy.load_state_dict({k: th.from_numpy(v.copy()) for k, v in tensors.items()})
        model.policy.set_training_mode(False)
    model.lc_name = str((meta.get("metadata") or {}).get("name") or p.name)
    return model


def import_sb3_zip_executing_its_code(
    zip_path: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    algo: str,
    profile: str,
    name: str | None = None,
    metadata: dict[str, Any] | None = None,
) -> Any:
    """Convert an SB3 ``model.zip`` into an agent artifact at ``out``. **This runs code from
    the zip**: SB3's format holds cloudpickled objects, and loading them executes whatever they
    were made to execute, with your permissions. Call it only on a file you trust (one you
    trained yourself); the artifact it writes then loads without unpickling anything.

    Args:
        zip_path: the SB3 zip (for example one written by RL Zoo or ``model.save``).
        out: the artifact directory to write (atomically).
        algo: ``"sac"``, ``"td3"`` or ``"ppo"``: the class the zip is loaded as.
        profile: the profile it serves (stored in the metadata).
        name: the agent's name (default: ``out``'s directory name).
        metadata: more fields for ``agent.json``'s metadata.

    Returns:
        The model as :func:`load_agent` then loads it from ``out``.
    """
    from lc_env.profiles import PROFILES
    from lc_env.validation import require_choice

    require_choice("profile", profile, tuple(PROFILES))
    cls = algorithm_class(algo)
    zip_path = Path(zip_path)
    if not zip_path.is_file():
        raise ValueError(f"zip_path: no file at {str(zip_path)!r}")
    model = cls.load(zip_path, device="cpu")
    meta = {**(metadata or {}), "name": name or Path(out).name, "algo": algo, "profile": profile,
            "imported_from": str(zip_path), "imported_sha256": sha256_hex(zip_path.read_bytes())}  # fmt: skip
    save_agent(model, out, meta)
    return load_agent(out)
