"""The agent artifact: an SB3 policy's weights in safetensors beside a checked ``agent.json``.

An agent artifact is a directory with

- ``manifest.json``: the size and sha256 of the two files below, checked before either is
  parsed (:mod:`planner.io.checked`);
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

import os
from pathlib import Path
from typing import Any

import numpy as np

from lc_env.profiles import PROFILES
from planner.agents.config import MAX_LAYER_WIDTH, MAX_LAYERS
from planner.agents.policy import algorithm_class
from planner.io import (
    MANIFEST_FILE,
    UnsupportedFormatVersion,
    atomic_directory,
    dumps,
    json_number,
    json_numbers,
    parse_document,
    read_document,
    reading_artifact,
    sha256_hex,
    short_repr,
    verified_files,
    write_manifest,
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

MAX_OBSERVATION_BOUND = 1e6  # |bound| of the observation space (SI values are below 300)

_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")
_EXTRACTORS = ("ObservationAffine", "FlattenExtractor")
_NET_ARCH_KEYS = {"sac": ("pi", "qf"), "td3": ("pi", "qf"), "ppo": ("pi", "vf")}
_DEFAULT_NET_ARCH = {"td3": [400, 300], "sac": [256, 256], "ppo": {"pi": [64, 64], "vf": [64, 64]}}
# The policy keywords each algorithm's MlpPolicy takes that this format stores, by type.
_KWARGS: dict[str, dict[str, type]] = {
    "td3": {"n_critics": int, "share_features_extractor": bool, "normalize_images": bool},
    "sac": {"n_critics": int, "share_features_extractor": bool, "normalize_images": bool,
            "log_std_init": float},
    "ppo": {"share_features_extractor": bool, "normalize_images": bool, "ortho_init": bool,
            "log_std_init": float},
}  # fmt: skip
_BASE_FIELDS = ("net_arch", "activation", "features_extractor", "observation_space", "action_space")


# --------------------------------------------------------------------------- architecture


def _architecture_of(model: Any, algo: str) -> dict[str, Any]:
    """The checked JSON description of ``model``'s policy that :func:`_rebuild` needs, or a
    ``ValueError`` naming what this format cannot describe (raised before anything is written)."""
    import torch as th
    from stable_baselines3.common.torch_layers import FlattenExtractor

    from planner.agents.policy import ObservationAffine

    mlp = getattr(model, "policy_aliases", {}).get("MlpPolicy")
    if mlp is None or type(model.policy) is not mlp:
        raise ValueError(f"only an MlpPolicy can be stored, got {type(model.policy).__name__}")
    kwargs = dict(getattr(model, "policy_kwargs", None) or {})
    if kwargs.pop("use_sde", False) or getattr(model, "use_sde", False):  # SAC adds it, False
        raise ValueError("agents with state-dependent exploration (use_sde) are not supported")
    if kwargs.pop("squash_output", False):
        raise ValueError("squash_output (SB3: only with use_sde) is not supported")
    extractor = kwargs.pop("features_extractor_class", FlattenExtractor)
    extractor_kwargs = kwargs.pop("features_extractor_kwargs", None) or {}
    if extractor is ObservationAffine:
        features = {"class": "ObservationAffine", "mode": extractor_kwargs.get("mode", "bounds")}
    elif extractor is FlattenExtractor:
        features = {"class": "FlattenExtractor"}
    else:
        raise ValueError(f"features extractor {extractor!r} is not one of {_EXTRACTORS}")
    activation = kwargs.pop("activation_fn", th.nn.Tanh if algo == "ppo" else th.nn.ReLU)
    if not (isinstance(activation, type) and activation.__name__ in _ACTIVATIONS):
        raise ValueError(f"activation {activation!r} is not one of {_ACTIVATIONS}")
    # The optimiser is not part of the policy's function: inference does not need it.
    kwargs.pop("optimizer_class", None)
    kwargs.pop("optimizer_kwargs", None)
    net_arch = kwargs.pop("net_arch", None)
    arch: dict[str, Any] = {
        "net_arch": _DEFAULT_NET_ARCH[algo] if net_arch is None else net_arch,
        "activation": activation.__name__,
        "features_extractor": features,
        "observation_space": _box_of(model.observation_space, 3),
        "action_space": _box_of(model.action_space, 1),
    }
    for key in _KWARGS[algo]:
        if key in kwargs:
            arch[key] = kwargs.pop(key)
    if kwargs:
        raise ValueError(f"policy_kwargs {sorted(kwargs)} cannot be stored in an agent artifact")
    return _checked_architecture(algo, arch)


def _box_of(space: Any, size: int) -> dict[str, list[float]]:
    import gymnasium as gym

    if not isinstance(space, gym.spaces.Box) or space.shape != (size,):
        raise ValueError(f"an agent's space must be a Box of shape ({size},), got {space!r}")
    return {"low": [float(v) for v in space.low], "high": [float(v) for v in space.high]}


def _checked_architecture(algo: str, arch: Any) -> dict[str, Any]:
    """``arch`` from ``agent.json`` checked field by field (types, names from the fixed lists,
    the keywords ``algo`` takes, sizes within bounds); a ``ValueError`` names the first bad one."""
    if not isinstance(arch, dict):
        raise ValueError(f"architecture must be an object, got {type(arch).__name__}")
    takes = _KWARGS[algo]
    unknown = sorted(set(arch) - set(_BASE_FIELDS) - set(takes))
    if unknown:
        raise ValueError(f"architecture has fields a {algo} policy does not take: {unknown}")
    missing = sorted(set(_BASE_FIELDS) - set(arch))
    if missing:
        raise ValueError(f"architecture lacks {missing}")
    out: dict[str, Any] = {}
    net = arch["net_arch"]
    if isinstance(net, dict):
        keys = _NET_ARCH_KEYS[algo]
        if sorted(net) != sorted(keys):
            raise ValueError(f"architecture.net_arch must have the keys {keys}, got {sorted(net)}")
        out["net_arch"] = {k: _widths(f"architecture.net_arch.{k}", net[k]) for k in keys}
    else:
        out["net_arch"] = _widths("architecture.net_arch", net)
    activation = arch["activation"]
    if not isinstance(activation, str) or activation not in _ACTIVATIONS:
        raise ValueError(
            f"architecture.activation must be one of {_ACTIVATIONS}, got {short_repr(activation)}"
        )
    out["activation"] = activation
    features = arch["features_extractor"]
    from planner.agents.policy import OBSERVATION_MODES

    ok = isinstance(features, dict) and features.get("class") in _EXTRACTORS
    if ok and features["class"] == "ObservationAffine":
        ok = set(features) == {"class", "mode"} and features["mode"] in OBSERVATION_MODES
    elif ok:
        ok = set(features) == {"class"}
    if not ok:
        raise ValueError(
            f"architecture.features_extractor must be {{class: one of {_EXTRACTORS}}} (with mode, "
            f"one of {OBSERVATION_MODES}, for ObservationAffine), got {short_repr(features)}"
        )
    out["features_extractor"] = dict(features)
    for key, kind in takes.items():
        if key not in arch:
            continue
        v = arch[key]
        if kind is bool and not isinstance(v, bool):
            raise ValueError(f"architecture.{key} must be true or false, got {short_repr(v)}")
        if kind is int and (isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 10):
            raise ValueError(
                f"architecture.{key} must be an integer in [1, 10], got {short_repr(v)}"
            )
        out[key] = json_number(f"architecture.{key}", v) if kind is float else v
    obs = _checked_box("architecture.observation_space", arch["observation_space"], 3)
    if max(abs(x) for x in obs["low"] + obs["high"]) > MAX_OBSERVATION_BOUND:
        raise ValueError(
            f"architecture.observation_space bounds must be within ±{MAX_OBSERVATION_BOUND:g}, "
            f"got {short_repr(obs)}"
        )
    out["observation_space"] = obs
    act = _checked_box("architecture.action_space", arch["action_space"], 1)
    if act != {"low": [-1.0], "high": [1.0]}:  # LaneChange-v0's action space
        raise ValueError(f"architecture.action_space must be [-1, 1], got {short_repr(act)}")
    out["action_space"] = act
    return out


def _widths(name: str, value: Any) -> list[int]:
    if not isinstance(value, list) or len(value) > MAX_LAYERS:
        raise ValueError(
            f"{name} must be a list of at most {MAX_LAYERS} widths, got {short_repr(value)}"
        )
    for w in value:
        if isinstance(w, bool) or not isinstance(w, int) or not 1 <= w <= MAX_LAYER_WIDTH:
            raise ValueError(
                f"{name} widths must be integers in [1, {MAX_LAYER_WIDTH}], got {short_repr(value)}"
            )
    return list(value)


def _checked_box(name: str, box: Any, size: int) -> dict[str, list[float]]:
    if not isinstance(box, dict) or set(box) != {"low", "high"}:
        raise ValueError(f"{name} must be an object with low and high, got {short_repr(box)}")
    low, high = (json_numbers(f"{name}.{end}", box[end], size) for end in ("low", "high"))
    if not all(a < b for a, b in zip(low, high)):
        raise ValueError(f"{name} bounds must have low < high, got {short_repr(box)}")
    return {"low": low, "high": high}


def _mlp_parameters(n_in: int, widths: list[int], n_out: int) -> int:
    sizes = [n_in, *widths, n_out] if n_out else [n_in, *widths]
    return sum((a + 1) * b for a, b in zip(sizes, sizes[1:]))


def _implied_parameters(algo: str, arch: dict[str, Any]) -> int:
    """A lower bound on the number of parameters the policy's ``state_dict`` holds (every
    network it stores: for TD3 the actor and the critics with their targets), so that an
    architecture too large for its weights file is refused before it is built."""
    net = arch["net_arch"]
    pi = net["pi"] if isinstance(net, dict) else net
    # A checked net_arch dict has pi and qf (sac, td3) or pi and vf (ppo).
    other = (net["qf"] if "qf" in net else net["vf"]) if isinstance(net, dict) else net
    critics = arch.get("n_critics", 2)
    if algo == "td3":
        return 2 * _mlp_parameters(3, pi, 1) + 2 * critics * _mlp_parameters(4, other, 1)
    if algo == "sac":
        return _mlp_parameters(3, pi, 1) + 2 * critics * _mlp_parameters(4, other, 1)
    return _mlp_parameters(3, pi, 1) + _mlp_parameters(3, other, 1)


def _rebuild(algo: str, arch: dict[str, Any]) -> Any:
    """A fresh float32 SB3 model of ``algo`` with the checked architecture ``arch`` (random
    weights, drawn from a forked torch generator so the caller's stream is left as it was)."""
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
    policy_kwargs: dict[str, Any] = {
        "activation_fn": getattr(th.nn, arch["activation"]),
        "net_arch": arch["net_arch"],
    }
    if features["class"] == "ObservationAffine":
        policy_kwargs["features_extractor_class"] = ObservationAffine
        policy_kwargs["features_extractor_kwargs"] = {"mode": features["mode"]}
    for key in _KWARGS[algo]:
        if key in arch:
            policy_kwargs[key] = arch[key]
    extra: dict[str, Any] = {"n_steps": 8, "batch_size": 8} if algo == "ppo" else {"buffer_size": 1}
    with th.random.fork_rng(devices=[]):
        # No seed=...: SB3 would reseed the caller's global generators.
        model = algorithm_class(algo)(
            "MlpPolicy", _Spaces(), policy_kwargs=policy_kwargs, device="cpu", **extra
        )
    model.policy.float()  # float32 whatever torch's default dtype is
    return model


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
    arch = _architecture_of(model, metadata["algo"])
    # np.array, not ascontiguousarray, which makes 0-d buffers (the layer's clip) 1-d.
    tensors = {
        k: np.array(v.detach().cpu().numpy(), order="C")
        for k, v in model.policy.state_dict().items()
    }
    blob = st_save(tensors)
    with atomic_directory(path, "agent") as tmp:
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
        write_manifest(tmp, (META_FILE, WEIGHTS_FILE))


def _agent_dir(path: str | os.PathLike[str]) -> Path:
    p = Path(path)
    if p.is_file() and p.name in (META_FILE, WEIGHTS_FILE, LEGACY_MODEL_FILE):
        p = p.parent
    if not p.exists():
        raise ValueError(f"path: no agent artifact at {str(p)!r}")
    if not (p / META_FILE).is_file():
        raise ValueError(f"{str(p)!r} is not an agent artifact: {META_FILE} is missing")
    return p


_LEGACY = (
    "format version 1 stores SB3's pickled model.zip, which is never loaded implicitly "
    "(unpickling runs code from the file). If you trust it, convert it with "
    "planner.agents.import_sb3_zip_executing_its_code"
)


def _read_checked(p: Path) -> tuple[dict[str, Any], bytes]:
    """``agent.json`` parsed and the weights' bytes, both verified against the manifest before
    either is parsed (:func:`planner.io.verified_files`)."""
    meta_path = p / META_FILE
    files = verified_files(p, (META_FILE,), {WEIGHTS_FILE: MAX_WEIGHTS_BYTES})
    if files is None:  # no manifest: a format-1 directory (refused by name), or a broken one
        try:
            read_document(meta_path, AGENT_FORMAT, AGENT_FORMAT_VERSION)
        except UnsupportedFormatVersion as exc:
            if exc.found == 1:
                raise ValueError(f"{meta_path}: {_LEGACY}") from None
            raise
        raise ValueError(f"{str(p)!r}: {MANIFEST_FILE} is missing (an agent artifact has one)")
    try:
        meta = parse_document(files[META_FILE], meta_path, AGENT_FORMAT, AGENT_FORMAT_VERSION)
    except UnsupportedFormatVersion as exc:
        if exc.found == 1:
            raise ValueError(f"{meta_path}: {_LEGACY}") from None
        raise
    with reading_artifact(meta_path):
        if not isinstance(meta.get("metadata"), dict):
            raise ValueError(f"metadata must be an object, got {short_repr(meta.get('metadata'))}")
        entry = meta["weights"]
        name = entry["file"]
        if name not in files:
            raise ValueError(f"weights file {name!r} is not in {MANIFEST_FILE}")
        data = files[name]
        if (entry.get("size"), entry.get("sha256")) != (len(data), sha256_hex(data)):
            raise ValueError(f"{p / str(name)}: size or checksum differs from {META_FILE}")
    return meta, data


def _parse_weights(p: Path, meta: dict[str, Any], data: bytes) -> dict[str, np.ndarray]:
    from safetensors.numpy import load as st_load

    try:
        return st_load(data)
    except Exception as exc:  # safetensors raises its own error types for a malformed header
        raise ValueError(
            f"{p / meta['weights']['file']}: not a safetensors file ({type(exc).__name__}: {exc})"
        ) from None


def agent_metadata(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The checked ``agent.json`` of the artifact at ``path`` (a directory or a file in it),
    with ``path`` added: the architecture is valid and the weights file's size and checksum
    match."""
    p = _agent_dir(path)
    meta, data = _read_checked(p)
    with reading_artifact(p / META_FILE):
        algorithm_class(meta["algo"])
        meta["architecture"] = _checked_architecture(meta["algo"], meta["architecture"])
        _parse_weights(p, meta, data)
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
    :func:`planner.agents.train` does and load ``model.policy.state_dict()`` into it. Its
    ``lc_profile`` is the profile ``agent.json`` says it serves.
    """
    import torch as th

    p = _agent_dir(path)
    meta, data = _read_checked(p)
    meta_path = p / META_FILE
    with reading_artifact(meta_path):
        algo = meta["algo"]
        algorithm_class(algo)
        arch = _checked_architecture(algo, meta["architecture"])
        implied = _implied_parameters(algo, arch)
        if 4 * implied > len(data):  # refused before building a network that large
            raise ValueError(
                f"the architecture implies at least {implied} float32 parameters, more than the "
                f"{len(data)}-byte weights file holds"
            )
        tensors = _parse_weights(p, meta, data)
        model = _rebuild(algo, arch)
        expected = model.policy.state_dict()
        if sorted(tensors) != sorted(expected):
            missing = sorted(set(expected) - set(tensors))
            extra = sorted(set(tensors) - set(expected))
            raise ValueError(
                f"weights do not fit the architecture (missing {missing[:5]}, unexpected "
                f"{[short_repr(k) for k in extra[:5]]})"
            )
        for name, want in expected.items():
            got = tensors[name]
            if got.dtype != np.float32 or tuple(got.shape) != tuple(want.shape):
                raise ValueError(
                    f"weights: tensor {name!r} is {got.dtype} {tuple(got.shape)}, the architecture "
                    f"needs float32 {tuple(want.shape)}"
                )
            # ObservationAffine's buffers: scale finite and > 0, clip > 0 (inf: no clipping).
            if name.endswith("features_extractor.scale"):
                bad = not (np.isfinite(got).all() and (got > 0).all())
            elif name.endswith("features_extractor.clip"):
                bad = not (got > 0).all()  # NaN fails too
            else:
                bad = not np.isfinite(got).all()
            if bad:
                raise ValueError(
                    f"weights: tensor {name!r} holds bad values {short_repr(got.tolist())}"
                )
        model.policy.load_state_dict({k: th.from_numpy(v.copy()) for k, v in tensors.items()})
        model.policy.set_training_mode(False)
    model.lc_name = str(meta["metadata"].get("name") or p.name)
    # The profile it serves (planner.catalog.served_profile: the study scores it against that).
    model.lc_profile = meta["profile"] if meta.get("profile") in PROFILES else None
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

    Observation statistics kept outside the zip (RL Zoo's ``vecnormalize.pkl``) are not carried
    over: fold them into the policy first (:func:`planner.agents.fold_vecnormalize`).
    """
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
