"""Configuration of case study 2 (docs/cs2.md): every value of the article's §V set-up, validated.

Positions are given normalised, (x, y) ∈ [−1, 1]² (the twin's half-ranges map them to m,
:meth:`gpff.machines.wirebonder.WirebonderParams.to_physical`); the study works in m inside.
"""

from __future__ import annotations

import dataclasses
import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gpff.cases.cs2.choices import DESIGN_PARAMETERS, DESIGNS, PARAMETER_NAMES, QUICK
from gpff.machines.wirebonder import CS2Motion, WirebonderParams
from gpff.validation import positive_scalar

__all__ = ["CS2Config", "DEFAULT_TEST_POSITIONS"]

Array = NDArray[np.float64]

#: The six test positions (normalised), chosen from the twin's motor-constant maps before any learning,
#: off the candidate grid (so never training positions): five where the x motor constant differs by 5–7 %
#: from the centre's, one (−0.17, 0.31) where its ripple phase equals the centre's (K_x within 0.1 %), and a
#: y motor constant from −5 % to +1.8 % of the centre's (two within 1 %: ripple phase about the centre's).
DEFAULT_TEST_POSITIONS: tuple[tuple[float, float], ...] = (
    (0.63, -0.37),
    (-0.71, 0.52),
    (0.27, 0.83),
    (-0.38, -0.66),
    (0.86, 0.14),
    (-0.17, 0.31),
)

_N_THETA = len(PARAMETER_NAMES)


@dataclass(frozen=True)
class CS2Config:
    """Every setting of CS2; the defaults are the article's §V on the wirebonder twin (docs/cs2.md).

    Parameters
    ----------
    twin
        The twin's physical parameters (:class:`~gpff.machines.wirebonder.WirebonderParams`).
    motion
        The fifth-order xy move (normalised distances 0.0075 and 0.0213).
    basis_time_shift
        Evaluate the eq. (37) basis at ``t_k + shift`` (s); 0 is the article's.
    n_trials
        ILC trials per position (20).
    data_trials
        (first, last) trials, 1-based and inclusive, whose θ estimates are the GP data (13, 20).
    n_positions
        Training positions per design, the start included (15).
    start
        The first training position, normalised (the centre).
    grid_points
        Candidate grid points per axis over [−1, 1]² (41: 1681 candidates, spacing 0.05).
    default_design
        The design whose GP is reported as ``gp`` (one of :data:`~gpff.cases.cs2.choices.DESIGNS`);
        both are learned and compared (docs/cs2.md says why this one).
    gp_mean
        Prior mean of every parameter GP: ``"constant"`` (estimated with the hyperparameters) or
        ``"zero"``. Constant by default: the parameters are an offset (the moving mass, ≈ 4.1 kg and
        1.6 kg) with a ripple of a few percent; a zero mean would make the signal variance carry the
        offset and the posterior revert to 0 kg between the data.
    prior_length_scale
        Length scales (x, y) of the stated prior, normalised (0.25, 0.25: a sixth of a magnet pitch
        along x, a fifth along y), used until ``min_positions_to_fit`` positions have data.
    prior_signal_std, prior_noise_std
        Per parameter (5, in θ's units): prior standard deviation of the GP (3 % of the nominal moving
        masses 4.1 kg and 1.6 kg for the accelerations) and of one estimate about it.
    min_positions_to_fit
        Hyperparameters are fitted (marginal likelihood) from this many distinct positions on (3).
    gp_restarts
        Random restarts of every hyperparameter fit (3).
    test_positions
        The evaluation positions, normalised, each off the candidate grid.
    eval_trials
        Repeated trials per method and test position for the measured errors (5).
    calibration_segments
        Segments of the traditional x motor-constant calibration along y = 0 (16).
    noise
        Learn and evaluate on the twin with its measurement noise and disturbances (the experiment);
        False for a noise-free study (diagnosis).
    seed
        Seed of every noise draw (per position and purpose, :func:`~gpff.cases.cs2.training.position_seed`).
    """

    twin: WirebonderParams = field(default_factory=WirebonderParams)
    motion: CS2Motion = field(default_factory=CS2Motion)
    basis_time_shift: float = 0.0
    n_trials: int = 20
    data_trials: tuple[int, int] = (13, 20)
    n_positions: int = 15
    start: tuple[float, float] = (0.0, 0.0)
    grid_points: int = 41
    default_design: str = "joint"
    gp_mean: str = "constant"
    prior_length_scale: tuple[float, float] = (0.25, 0.25)
    prior_signal_std: tuple[float, ...] = (0.123, 1.0, 0.048, 1.0, 1e-8)
    prior_noise_std: tuple[float, ...] = (4e-3, 0.3, 1.6e-3, 0.3, 5e-9)
    min_positions_to_fit: int = 3
    gp_restarts: int = 3
    test_positions: tuple[tuple[float, float], ...] = DEFAULT_TEST_POSITIONS
    eval_trials: int = 5
    calibration_segments: int = 16
    noise: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.twin, WirebonderParams):
            raise ValueError(f"CS2Config.twin must be a WirebonderParams, got {type(self.twin).__name__}")
        if not isinstance(self.motion, CS2Motion):
            raise ValueError(f"CS2Config.motion must be a CS2Motion, got {type(self.motion).__name__}")
        _set(self, "basis_time_shift", _scalar(self.basis_time_shift, "basis_time_shift", allow_zero=True))
        for name, low in (
            ("n_trials", 1),
            ("n_positions", 1),
            ("grid_points", 3),
            ("min_positions_to_fit", 1),
            ("gp_restarts", 0),
            ("eval_trials", 1),
            ("calibration_segments", 2),
            ("seed", 0),
        ):
            _set(self, name, _integer(getattr(self, name), name, low))
        first, last = (_integer(v, "data_trials", 1) for v in _pair(self.data_trials, "data_trials"))
        if not first <= last <= self.n_trials:
            raise ValueError(
                f"CS2Config.data_trials = {(first, last)}: give (first, last) with 1 <= first <= last <= n_trials "
                f"= {self.n_trials} (trials counted from 1; the article keeps 13–20 of 20)"
            )
        _set(self, "data_trials", (first, last))
        if self.n_positions > self.grid_points**2:
            raise ValueError(
                f"CS2Config.n_positions = {self.n_positions} exceeds the {self.grid_points**2} candidates; "
                "raise grid_points or lower n_positions"
            )
        if self.default_design not in DESIGNS:
            raise ValueError(f"CS2Config.default_design must be one of {DESIGNS}, got {self.default_design!r}")
        if self.gp_mean not in ("constant", "zero"):
            raise ValueError(f"CS2Config.gp_mean must be 'constant' or 'zero', got {self.gp_mean!r}")
        _set(self, "start", _position(self.start, "start"))
        scales = _pair(self.prior_length_scale, "prior_length_scale")
        _set(self, "prior_length_scale", tuple(_scalar(v, "prior_length_scale") for v in scales))
        for name in ("prior_signal_std", "prior_noise_std"):
            values = tuple(getattr(self, name)) if isinstance(getattr(self, name), (tuple, list)) else None
            if values is None or len(values) != _N_THETA:
                raise ValueError(
                    f"CS2Config.{name} must hold {_N_THETA} numbers, one per parameter {list(PARAMETER_NAMES)}"
                )
            _set(self, name, tuple(_scalar(v, name) for v in values))
        tests = self.test_positions
        if not isinstance(tests, (tuple, list)) or len(tests) == 0:
            raise ValueError("CS2Config.test_positions must list at least one normalised (x, y) position")
        checked = tuple(_position(p, "test_positions") for p in tests)
        grid = self.candidates_normalised
        for p in checked:
            if np.min(np.max(np.abs(grid - np.asarray(p)), axis=1)) <= 1e-9:
                raise ValueError(
                    f"CS2Config.test_positions: {list(p)} lies on the candidate grid ({self.grid_points} points per "
                    "axis), so a design could train there; give test positions off the grid"
                )
        _set(self, "test_positions", checked)
        if not isinstance(self.noise, (bool, np.bool_)):
            raise ValueError(f"CS2Config.noise must be True or False, got {self.noise!r}")

    # ------------------------------------------------------------------ derived
    @property
    def candidates_normalised(self) -> Array:
        """Candidate grid, normalised, (grid_points², 2), C order (x slow, y fast)."""
        g = np.linspace(-1.0, 1.0, self.grid_points)
        xx, yy = np.meshgrid(g, g, indexing="ij")
        return np.column_stack([xx.ravel(), yy.ravel()])

    @property
    def test_positions_m(self) -> Array:
        """Test positions in m, (n_test, 2)."""
        return self.twin.to_physical(np.array(self.test_positions))

    @property
    def start_m(self) -> Array:
        """The first training position in m, (2,)."""
        return self.twin.to_physical(np.array(self.start))

    def quick(self) -> CS2Config:
        """The same study reduced to :data:`~gpff.cases.cs2.choices.QUICK` (tests, previews)."""
        return dataclasses.replace(self, **QUICK)  # type: ignore[arg-type]

    def describe(self) -> dict[str, Any]:
        """JSON-compatible description of every setting (SI units; positions normalised)."""
        out: dict[str, Any] = {
            "twin": dataclasses.asdict(self.twin),
            "motion": dataclasses.asdict(self.motion),
            "design_parameters": {k: list(v) for k, v in DESIGN_PARAMETERS.items()},
            "parameter_names": list(PARAMETER_NAMES),
        }
        for f in dataclasses.fields(self):
            if f.name not in ("twin", "motion"):
                value = getattr(self, f.name)
                out[f.name] = _plain(value)
        return out


def _plain(value: Any) -> Any:
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    return value


def _set(obj: CS2Config, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


def _scalar(value: object, name: str, allow_zero: bool = False) -> float:
    try:
        return positive_scalar(value, name, allow_zero=allow_zero)
    except ValueError as exc:
        raise ValueError(f"CS2Config.{exc}") from None


def _integer(value: object, name: str, low: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral) or int(value) < low:
        raise ValueError(f"CS2Config.{name} must be an integer >= {low}, got {value!r}")
    return int(value)


def _pair(value: object, name: str) -> tuple[Any, Any]:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"CS2Config.{name} must hold two values, got {value!r}")
    return value[0], value[1]


def _position(value: object, name: str) -> tuple[float, float]:
    """A normalised (x, y) in [−1, 1]², or ValueError naming ``name``."""
    x, y = _pair(value, name)
    out = []
    for v in (x, y):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real) or not np.isfinite(float(v)):
            raise ValueError(f"CS2Config.{name}: {value!r} must be two finite numbers (normalised x, y)")
        out.append(float(v))
    if max(abs(out[0]), abs(out[1])) > 1.0:
        raise ValueError(
            f"CS2Config.{name}: {out} lies outside [−1, 1]²; positions are normalised to the stroke "
            "(x = ±1 at ±half_range_x, y = ±1 at ±half_range_y)"
        )
    return out[0], out[1]
