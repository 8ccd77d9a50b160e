"""A campaign's result for new tasks and for real-time targets: ``gpff campaign feedforward`` and ``export``.

Reference files use the layouts of the file exchange (:mod:`gpff.signals_io`; ``.npz``, ``.mat``,
``.csv`` by suffix): a field ``ts`` (s), a signal ``reference`` -- (N,) for one axis, (N, n_axes)
otherwise; in CSV the column ``reference`` or ``reference_<axis>`` -- with its unit in
``reference_unit`` (``m``, ``mm``, ``um``, ``nm``), and optionally ``axes`` (the CSV column names)
and ``kind`` (``gpff-reference``; a trial request file is accepted too). The reference is the motion
relative to ``--position``, as in a trial request.

The result file (same layouts) holds ``kind`` = ``gpff-feedforward``, ``format_version``,
``campaign_id``, ``ts``, ``n_samples``, ``signal_shape``, ``position`` (m), ``evaluation``
(``frozen at start|middle|end`` or ``along the trajectory``), ``theta_position`` (m, the frozen
evaluation's position), the signals ``reference`` (m), ``feedforward`` (N) and ``feedforward_std``
(N, the pointwise posterior standard deviation of f), with their units.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from gpff.signals_io import REQUEST_KIND, TS_RTOL, atomic_write_bytes
from gpff.signals_io.datatypes import FORMAT_VERSION, Field
from gpff.signals_io.files import encode_file, load_file

__all__ = ["FEEDFORWARD_KIND", "REFERENCE_KIND", "export_campaign", "read_reference", "write_feedforward"]

#: The ``kind`` of a reference file (optional in the file) and of a result file.
REFERENCE_KIND = "gpff-reference"
FEEDFORWARD_KIND = "gpff-feedforward"


def read_reference(path: str | Path, ts: float, n_axes: int) -> tuple[np.ndarray, tuple[str, ...] | None]:
    """The reference of a file, (N,) or (N, n_axes) in m, checked against the campaign's ``ts`` (s).

    Raises
    ------
    SignalFileError
        Missing or malformed fields, NaN/inf, an unknown unit, fewer than 2 samples, another
        number of axes, or a sampling time that differs from ``ts`` by more than TS_RTOL.
    """
    raw = load_file(path)
    if raw.has("kind"):
        kind = raw.text("kind")
        if kind not in (REFERENCE_KIND, REQUEST_KIND):
            raise raw.fail(f"kind is {kind!r}, expected {REFERENCE_KIND!r}", "give a reference (or trial request) file")
    step = raw.scalar("ts")
    if abs(step - ts) > TS_RTOL * ts:
        raise raw.fail(
            f"ts = {step!r} s differs from the campaign's reference.ts = {ts!r} s",
            f"sample the reference at {ts!r} s: the learned parameters hold for that sampling time",
        )
    axes = tuple(a.strip() for a in raw.text("axes").split(",")) if raw.has("axes") else None
    if raw.columns is not None:
        names = [c for c in raw.columns if c == "reference" or c.startswith("reference_")]
        n = len(raw.columns[names[0]]) if names else 0
    else:
        if not raw.has("reference"):
            raise raw.fail("missing signal 'reference'", "store the reference motion (m) as 'reference'")
        arr = np.asarray(raw.fields["reference"])
        n = arr.size if n_axes == 1 else (arr.shape[0] if arr.ndim == 2 else 0)
    if n < 2:
        raise raw.fail(
            f"the reference has {n} samples (or no column 'reference*'), fewer than 2",
            "give the whole motion, one row per sample",
        )
    shape = (n,) if n_axes == 1 else (n, n_axes)
    reference = raw.signal("reference", shape, axes if n_axes > 1 else None, "give one column per axis")
    return reference * raw.unit("reference_unit", "length"), axes if n_axes > 1 else None


def parse_position(text: str, dim: int) -> np.ndarray:
    """``--position`` as (d,) m: comma-separated numbers."""
    try:
        values = np.array([float(x) for x in text.split(",")], dtype=float)
    except ValueError:
        raise ValueError(f"--position must be {dim} comma-separated numbers of metres, got {text!r}") from None
    if values.shape != (dim,) or not np.all(np.isfinite(values)):
        raise ValueError(f"--position must be {dim} finite comma-separated number(s) of metres, got {text!r}")
    return values


def write_feedforward(
    campaign: Any, reference_path: str | Path, position: str, out: str | Path, at: str = "start", along: bool = False
) -> tuple[Path, str]:
    """Compute a task's feedforward from the campaign's learned θ(p) and write it to ``out``; returns (path, evaluation)."""
    ff = campaign.feedforward()
    cfg = campaign.config
    p = parse_position(position, ff.dim)
    reference, axes = read_reference(reference_path, cfg.reference.ts, ff.n_axes)
    out = Path(out)
    if along:
        f, std = ff.along_trajectory(reference, p, return_std=True)
        evaluation, theta_at = "along the trajectory", p
    else:
        band = ff.bounds(reference, p, 1.0, at=at)
        f, std = band.mean, band.std
        evaluation, theta_at = f"frozen at {at}", band.position
    header: dict[str, Field] = {
        "kind": FEEDFORWARD_KIND,
        "format_version": FORMAT_VERSION,
        "ts": float(cfg.reference.ts),
        "n_samples": int(reference.shape[0]),
        "signal_shape": np.array(reference.shape, dtype=np.int64),
        "position": p,
        "position_unit": "m",
        "evaluation": evaluation,
        "theta_position": np.asarray(theta_at, dtype=float),
        "reference_unit": "m",
        "feedforward_unit": "N",
        "feedforward_std_unit": "N",
    }
    if campaign.campaign_id is not None:
        header["campaign_id"] = campaign.campaign_id
    if axes is not None:
        header["axes"] = ",".join(axes)
    signals = {"reference": (reference, axes), "feedforward": (f, axes), "feedforward_std": (std, axes)}
    return atomic_write_bytes(out, encode_file(out, header, signals)), evaluation


def export_campaign(campaign: Any, fmt: str, out: str | Path, prefix: str = "gpff") -> list[Path]:
    """Write the campaign's learned feedforward as JSON (``out``) or C (``out``.h and ``out``.c); returns the paths."""
    from gpff.export import write_c, write_json

    ff = campaign.feedforward()
    if fmt == "json":
        return [write_json(ff, out)]
    if fmt == "c":
        return list(write_c(ff, out, prefix=prefix))
    raise ValueError(f"--format must be json or c, got {fmt!r}")
