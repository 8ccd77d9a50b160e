"""A toy two-axis machine for the multi-axis campaign tests, and a command line that knows it.

Two decoupled rigid masses (x and y) under decentralised lead controllers tuned on the
nominal masses; the true masses depend on the 2-D position p = (p_x, p_y) in m:
m_x(p) = 2 (1 + 0.5 p_x) kg and m_y(p) = 1 (1 + 0.4 p_y + 0.2 p_x) kg, and y has viscous
friction c_y = 0.5 N s/m. So θ = [k_fa,x, k_fa,y, k_fv,y] learns ≈ [m_x(p), m_y(p), c_y].

``python multi_axis_toy.py ARGS…`` is ``gpff ARGS…`` with the toy kind registered (the
tests run the command line in a subprocess with it once).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from gpff.campaign.schema_base import NonNegative, key_field
from gpff.machines.registry import MachineConfig, machine_kinds, register_machine, unregister_machine

if TYPE_CHECKING:  # pragma: no cover
    from gpff.loop import ClosedLoop
    from gpff.machines.simulated import SimulatedMachine

KIND = "toy-xy"
NOMINAL_MASS = (2.0, 1.0)  # kg, x and y
BANDWIDTH_HZ = 10.0
FRICTION_Y = 0.5  # N s/m


def true_masses(p: Any) -> tuple[float, float]:
    """The toy's masses (kg) at position p (2,), m."""
    return NOMINAL_MASS[0] * (1 + 0.5 * float(p[0])), NOMINAL_MASS[1] * (1 + 0.4 * float(p[1]) + 0.2 * float(p[0]))


def true_loop(p: Any, ts: float) -> ClosedLoop:
    """The toy's closed loop at position p (2,), m; ts in s."""
    import control  # imported when a loop is built: the command line stays as quick to start as gpff

    from gpff.controllers import lead_controller
    from gpff.loop import ClosedLoop

    mx, my = true_masses(p)
    plant = control.append(
        control.ss(control.tf([1.0], [mx, 0.0, 0.0])), control.ss(control.tf([1.0], [my, FRICTION_Y, 0.0]))
    )
    controller = control.append(*(lead_controller(m, BANDWIDTH_HZ) for m in NOMINAL_MASS))
    return ClosedLoop(plant, controller, ts=ts)


class ToyXYConfig(MachineConfig):
    """``kind = "toy-xy"``: two decoupled, position-dependent masses."""

    kind: Literal["toy-xy"] = key_field("toy-xy", "a toy two-axis machine")
    noise_std: NonNegative = key_field(0.0, "white measurement noise per axis", unit="m")


def _build(section: ToyXYConfig, ctx: Any) -> SimulatedMachine:
    from gpff.machines.simulated import SimulatedMachine

    cfg = ctx.config
    return SimulatedMachine(
        lambda p: true_loop(p, cfg.reference.ts),
        noise_std=section.noise_std,
        seed=cfg.seed,
        lower=cfg.domain.lower,
        upper=cfg.domain.upper,
        start_trial=ctx.start_trial,
    )


def register() -> None:
    """Register the toy kind (once)."""
    if KIND not in machine_kinds():
        register_machine(KIND, ToyXYConfig, _build)


def unregister() -> None:
    """Remove the toy kind again."""
    unregister_machine(KIND)


SEED = 5
NOISE_STD = 1e-9  # m

#: A 2-axis, 2-D-domain campaign with a sequential MI design; ``{machine}`` is the [machine] table's body.
TEMPLATE = """\
[campaign]
seed = 5

[machine]
{machine}

[reference]
kind = "fourth_order"
axes = ["x", "y"]
distance = [0.5e-3, 0.3e-3]
vmax = 1e-3
amax = [1e-2, 2e-2]
jmax = 0.25
smax = 20.0
ts = 2e-3

[basis]
terms = [
  {{ axis = 0, order = 2 }},
  {{ axis = 1, order = 2 }},
  {{ axis = 1, order = 1 }},
]

[model]
kind = "mass"
mass = [2.0, 1.0]
bandwidth_hz = 10.0

[ilc]
trials = 2

[domain]
lower = [-0.2, -0.2]
upper = [0.2, 0.2]
step = [0.1, 0.1]

[gp]
noise_variance = [1e-6, 1e-6, 1e-6]
min_positions_to_fit = 3
n_restarts = 1
kernels = {{ type = "rbf", length_scale = [0.3, 0.3], variance = 1.0 }}

[design]
strategy = "sequential_mi"
initial = [[0.0, 0.0]]
parameters = [0, 1]

[stop]
n_positions = 3
"""


def config_text(machine: str = "toy") -> str:
    """The template with the toy machine (``"toy"``) or a file-exchange machine of format ``machine``."""
    if machine == "toy":
        body = f'kind = "{KIND}"\nnoise_std = {NOISE_STD!r}'
    else:
        body = f'kind = "file-exchange"\nformat = "{machine}"'
    return TEMPLATE.format(machine=body)


def answer(request: Any, k: int) -> np.ndarray:
    """The error (N, 2), m, of the request's trial run as global trial ``k`` on the toy (the target's job).

    The noise is that of trial k, ``SeedSequence(SEED, spawn_key=(k,))``, written out here.
    """
    loop = true_loop(request.position, request.ts)
    rng = np.random.default_rng(np.random.SeedSequence(SEED, spawn_key=(k,)))
    noise = rng.normal(0.0, NOISE_STD, size=request.reference.shape)
    return loop.simulate(request.reference, request.feedforward, noise=noise).error


if __name__ == "__main__":
    from gpff.cli import main

    register()
    sys.exit(main(sys.argv[1:]))
