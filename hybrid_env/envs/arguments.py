"""Constructor arguments of the block-assembly env: accepted values and their checks.

Every check raises :class:`EnvSpecError` with a message naming the argument, the value refused
and what is accepted.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from hybrid_env.display import NoDisplayError
from hybrid_env.envs.rewards import REWARD_TYPES
from hybrid_env.errors import HybridEnvError
from hybrid_env.robot_model import RobotModel, RobotModelError, robot_model
from hybrid_env.safety import PROFILES, SafetyFile, load_safety, profile_path
from hybrid_env.scene.cameras import DEPTH_HEIGHT, DEPTH_WIDTH
from hybrid_env.scene.work_cell import Scene

IMPEDANCE_MODES: tuple[str, ...] = ("fixed", "variable")
RENDER_MODES: tuple[str, ...] = ("human", "rgb_array", "depth_array")
CAMERAS: tuple[str, ...] = ("front", "top")
OBSERVATION_MODES: tuple[str, ...] = ("state", "rgbd")
MIN_OBSERVED_IMAGE = 36
"""Smallest height and width (pixels) of the ``rgbd`` image: what NatureCNN's three
convolutions (8 stride 4, 4 stride 2, 3 stride 1) need."""
MIN_IMAGE_SIZE, MAX_IMAGE_SIZE = 16, 4096
"""Accepted range of the rendered image's width and height (pixels)."""
SAFETY_OFF = "off"
"""The ``safety`` argument that switches the safety controller off."""
SUBSTEP_TOLERANCE = 1e-9
"""How far (in physics steps) the control period may be from a whole number of them."""


class EnvSpecError(HybridEnvError, ValueError):
    """An invalid constructor argument of an env."""


class NoDisplayEnvError(EnvSpecError, NoDisplayError):
    """``render_mode='human'`` where no window can be opened (an :class:`EnvSpecError` as it
    always was, and a :class:`~hybrid_env.display.NoDisplayError`)."""


def check_choices(
    reward_type: str,
    impedance_mode: str,
    render_mode: str | None,
    camera: str,
    width: int,
    height: int,
) -> None:
    """Check the string options and the image size (pixels) of the env.

    Raises:
        EnvSpecError: an unknown option, or a width or height that is not an integer in
            [:data:`MIN_IMAGE_SIZE`, :data:`MAX_IMAGE_SIZE`].
    """
    if reward_type not in REWARD_TYPES:
        raise EnvSpecError(
            f"unknown reward_type {reward_type!r}; accepted: {', '.join(REWARD_TYPES)}"
        )
    if impedance_mode not in IMPEDANCE_MODES:
        raise EnvSpecError(
            f"unknown impedance_mode {impedance_mode!r}; accepted: {', '.join(IMPEDANCE_MODES)}"
        )
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise EnvSpecError(
            f"unknown render_mode {render_mode!r}; accepted: None, {', '.join(RENDER_MODES)}"
        )
    if camera not in CAMERAS:
        raise EnvSpecError(f"unknown camera {camera!r}; accepted: {', '.join(CAMERAS)}")
    if not (
        isinstance(width, int)
        and isinstance(height, int)
        and MIN_IMAGE_SIZE <= width <= MAX_IMAGE_SIZE
        and MIN_IMAGE_SIZE <= height <= MAX_IMAGE_SIZE
    ):
        raise EnvSpecError(
            f"width and height must be integers in [{MIN_IMAGE_SIZE}, {MAX_IMAGE_SIZE}], "
            f"got {width!r}, {height!r}"
        )


def control_substeps(control_freq: float, timestep: float) -> int:
    """The number of physics steps of ``timestep`` (s) in one control period of ``control_freq``
    (Hz).

    Raises:
        EnvSpecError: ``control_freq`` not a positive number, or its period not a whole number
            of physics steps.
    """
    if not np.isfinite(control_freq) or control_freq <= 0:
        raise EnvSpecError(f"control_freq must be a positive number of Hz, got {control_freq!r}")
    substeps = 1.0 / (control_freq * timestep)
    if abs(substeps - round(substeps)) > SUBSTEP_TOLERANCE or round(substeps) < 1:
        raise EnvSpecError(
            f"the control period 1/{control_freq} s must be a whole number of {timestep} s "
            f"physics steps (e.g. control_freq 10, 20, 25, 50, 100)"
        )
    return round(substeps)


def offset_range(
    name: str, value: float | tuple[tuple[float, float], tuple[float, float]]
) -> np.ndarray:
    """A (2, 2) array [[x_low, x_high], [y_low, y_high]] (m) from a number r (= ±r) or pairs.

    Raises:
        EnvSpecError: a negative or non-finite number, or pairs that are not finite, low <= high.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        if not np.isfinite(arr) or arr < 0:
            raise EnvSpecError(
                f"{name} must be a range >= 0 m or [[x_lo, x_hi], [y_lo, y_hi]], got {value!r}"
            )
        return np.array([[-arr, arr], [-arr, arr]], dtype=float)
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)) or np.any(arr[:, 0] > arr[:, 1]):
        raise EnvSpecError(
            f"{name} must be a range >= 0 m or [[x_lo, x_hi], [y_lo, y_hi]], got {value!r}"
        )
    return arr


MAX_YAW_VARIATION = math.pi
"""Largest yaw (rad) a yaw range may reach on either side: half a turn."""


def yaw_range(name: str, value: float | tuple[float, float]) -> np.ndarray:
    """A (2,) array [low, high] (rad, about world z) from a number r (= ±r) or a pair.

    The range is added to the layout's yaw each episode; a pair with ``low == high`` turns
    every episode by that angle.

    Raises:
        EnvSpecError: a negative or non-finite number, a pair that is not finite with
            low <= high, or a bound beyond ±:data:`MAX_YAW_VARIATION`.
    """
    accepted = (
        f"{name} must be a range r in [0, {MAX_YAW_VARIATION:.4f}] rad (for ±r) or a pair "
        f"[low, high] with -{MAX_YAW_VARIATION:.4f} <= low <= high <= {MAX_YAW_VARIATION:.4f} "
        f"rad, got {value!r}"
    )
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise EnvSpecError(accepted) from error
    if arr.shape == ():
        if not np.isfinite(arr) or not 0.0 <= arr <= MAX_YAW_VARIATION:
            raise EnvSpecError(accepted)
        return np.array([-arr, arr], dtype=float)
    if (
        arr.shape != (2,)
        or not np.all(np.isfinite(arr))
        or arr[0] > arr[1]
        or np.any(np.abs(arr) > MAX_YAW_VARIATION)
    ):
        raise EnvSpecError(accepted)
    return arr


def draw_in(rng: np.random.Generator, bounds: np.ndarray) -> float:
    """A uniform draw from ``[low, high]``, or ``low`` without drawing when the range is a
    single value (so an env without a yaw variation draws exactly what it drew before)."""
    low, high = float(bounds[0]), float(bounds[1])
    return low if low == high else float(rng.uniform(low, high))


def draw_layout(
    scene: Scene,
    rng: np.random.Generator,
    home: tuple[np.ndarray, np.ndarray],
    offsets: tuple[np.ndarray, np.ndarray],
    yaws: tuple[np.ndarray, np.ndarray],
) -> None:
    """Move the feeder and the assembly site for a new episode (:meth:`Scene.move_layout`).

    Args:
        scene: the work cell.
        rng: the episode's generator: the feeder's, then the site's offset, then their yaws.
        home: the feeder's and the site's home positions (m, world x, y).
        offsets: their offset ranges ((2, 2): x and y rows of [low, high], m).
        yaws: their yaw ranges ([low, high], rad about world z, added to the configured yaw).
            A range of one value is not drawn (:func:`draw_in`), so an env without yaw
            variations draws the offsets, start configuration and perception errors it drew
            before they existed.
    """
    feeder = home[0] + rng.uniform(offsets[0][:, 0], offsets[0][:, 1])
    assembly = home[1] + rng.uniform(offsets[1][:, 0], offsets[1][:, 1])
    config = scene.config
    feeder_yaw = config.feeder_yaw + draw_in(rng, yaws[0])
    assembly_yaw = config.assembly_yaw + draw_in(rng, yaws[1])
    scene.move_layout(feeder, assembly, feeder_yaw, assembly_yaw)


def safety_config(value: str | Path) -> SafetyFile | None:
    """The safety configuration of the ``safety`` argument: a stored profile
    (:data:`hybrid_env.safety.PROFILES`), ``"off"`` (None) or the path of a YAML file.

    Raises:
        EnvSpecError: neither a profile, ``"off"`` nor an existing file.
        SafetyConfigError: a file that is not a valid safety configuration.
    """
    if value == SAFETY_OFF:
        return None
    if isinstance(value, str) and value in PROFILES:
        return load_safety(profile_path(value))
    if isinstance(value, str | Path) and Path(value).is_file():
        return load_safety(value)
    raise EnvSpecError(
        f"unknown safety {value!r}; accepted: {', '.join(PROFILES)}, {SAFETY_OFF} "
        "or the path of a safety configuration file (YAML)"
    )


def check_robot_model(value: str | RobotModel) -> RobotModel:
    """The env's ``robot_model``: ``"ideal"``, ``"realistic"`` or a :class:`RobotModel`.

    Raises:
        EnvSpecError: another name or value (the message lists what is accepted).
    """
    try:
        return robot_model(value)
    except RobotModelError as exc:
        raise EnvSpecError(str(exc)) from exc


def check_observation_mode(mode: str, image_size: tuple[int, int]) -> tuple[int, int] | None:
    """The (height, width) in pixels of the ``rgbd`` observation's image, None in ``state``
    mode (:mod:`hybrid_env.envs.images`).

    Raises:
        EnvSpecError: an unknown mode, or an image size that is not two integers, the height in
            [:data:`MIN_OBSERVED_IMAGE`, 480] and the width in [:data:`MIN_OBSERVED_IMAGE`,
            848] (the depth stream's resolution).
    """
    if mode not in OBSERVATION_MODES:
        raise EnvSpecError(
            f"unknown observation_mode {mode!r}; accepted: {', '.join(OBSERVATION_MODES)}"
        )
    size = tuple(image_size) if isinstance(image_size, tuple | list) else ()
    if not (
        len(size) == 2
        and all(isinstance(n, int) and not isinstance(n, bool) for n in size)
        and MIN_OBSERVED_IMAGE <= size[0] <= DEPTH_HEIGHT
        and MIN_OBSERVED_IMAGE <= size[1] <= DEPTH_WIDTH
    ):
        raise EnvSpecError(
            f"image_size must be (height, width) integers, height in [{MIN_OBSERVED_IMAGE}, "
            f"{DEPTH_HEIGHT}] and width in [{MIN_OBSERVED_IMAGE}, {DEPTH_WIDTH}] pixels, got "
            f"{image_size!r}"
        )
    return (size[0], size[1]) if mode == "rgbd" else None
