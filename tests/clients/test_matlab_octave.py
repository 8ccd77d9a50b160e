"""The MATLAB client (clients/matlab/) run in GNU Octave: a campaign driven through it, and its export evaluation.

1. A file-exchange campaign (format .mat, the small template of the campaign tests) is driven with
   ``gpff campaign next`` / ``gpff campaign ingest`` until finished, one Octave process playing the
   machine's real-time target (octave_machine.m): it reads each request with gpff_read_request,
   simulates a known static machine and writes the measurement with gpff_write_measurement. Checked:
   what Octave read equals Python's read_request, every measured file holds the error the known
   machine gives (computed here independently), the store holds every trial with that error, and the
   JSON export of the finished campaign passes gpff_load_export's content-hash check (its canonical
   text equals gpff.export.canonical_bytes) while a tampered copy and another schema version are refused.
2. Exports of two-parameter 2-D models with every kernel node type are evaluated in one Octave process
   at 200 random positions: gpff_theta (mean, variance) against ``gpff.export.load_json(...).predict``,
   and gpff_feedforward (with gpff_derivatives of a sampled reference) against the Python feedforward,
   frozen and along the trajectory, to 1e-10 relative.

Octave must be installed (.ci/run installs octave-cli); only outside CI (env CI unset) does a missing
octave-cli skip, saying so.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from sklearn.gaussian_process import kernels as skk

from gpff.basis import Basis, Term, difference
from gpff.campaign.store import Store
from gpff.cli import main
from gpff.export import canonical_bytes, content_hash, load_json, write_json
from gpff.feedforward import PositionDependentFeedforward
from gpff.gp import ParameterModel
from gpff.kernel_registry import DEFAULT_KERNELS
from gpff.kernels import ReflectiveSymmetric
from gpff.signals_io import read_measurement, read_request

ROOT = Path(__file__).resolve().parents[2]
CLIENT = ROOT / "clients" / "matlab"
HERE = Path(__file__).resolve().parent
TEMPLATE = ROOT / "tests" / "campaign" / "data" / "small-campaign.toml"


@pytest.fixture(scope="module")
def octave() -> str:
    """The octave-cli executable: required in CI, a skip with the reason outside CI only."""
    exe = shutil.which("octave-cli")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("octave-cli is not installed, but CI must run the Octave tests (.ci/run installs it)")
        pytest.skip("octave-cli is not installed (apt-get install octave); CI installs and runs it")
    return exe


def _octave_cmd(exe: str, code: str) -> list[str]:
    paths = f"addpath('{CLIENT}'); addpath('{HERE}');"
    return [exe, "--no-gui", "--quiet", "--norc", "--eval", paths + code]


def _run_octave(exe: str, code: str) -> str:
    proc = subprocess.run(_octave_cmd(exe, code), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, f"Octave failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _gpff(*args: str | os.PathLike[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


def _machine_error(position: np.ndarray, reference: np.ndarray, feedforward: np.ndarray, ts: float) -> np.ndarray:
    """The error of octave_machine.m's known machine, computed here with gpff.basis.difference."""
    m = 0.16 + 0.2 * position[0] ** 2
    return (m * difference(reference, 2, ts) + 2e-5 * difference(reference, 4, ts) - feedforward) / 2e3


# ------------------------------------------------------------------------------------------ 1. the loop
def test_campaign_driven_from_octave(octave, tmp_path):
    config = tmp_path / "fx.toml"
    config.write_text(
        TEMPLATE.read_text(encoding="utf-8") + '\n[machine]\nkind = "file-exchange"\nformat = ".mat"\n',
        encoding="utf-8",
    )
    directory = tmp_path / "campaign"
    assert _gpff("campaign", "init", directory, "--config", config)[0] == 0
    outbox, inbox, echo = directory / "outbox", directory / "inbox", tmp_path / "echo"
    inbox.mkdir(exist_ok=True)
    echo.mkdir()
    machine = subprocess.Popen(
        _octave_cmd(octave, f"octave_machine('{outbox}', '{inbox}', '{echo}', 300);"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    requests = []
    try:
        while True:
            rc, out, err = _gpff("campaign", "next", directory)
            assert rc == 0, err
            if out.startswith("campaign finished"):
                break
            request = Path(out.strip())
            measured = inbox / request.name.replace(".request.mat", ".measured.mat")
            while not measured.exists():
                assert machine.poll() is None, f"the Octave machine exited: {machine.communicate()}"
                time.sleep(0.01)
            rc, out, err = _gpff("campaign", "ingest", directory, measured)
            assert rc == 0, err
            requests.append((request, measured))
            assert len(requests) <= 15, "the campaign does not finish"
    finally:
        (outbox / "STOP").touch()
        stdout, stderr = machine.communicate(timeout=60)
    assert machine.returncode == 0, stderr
    assert f"answered {len(requests)} requests" in stdout
    assert len(requests) == 5 * 3  # 5 positions x 3 trials: the template's stop rule

    store = Store.open(directory, readonly=True)
    try:
        trials = store.trials()
        statuses = [r.status for r in store.requests()]
        campaign_id = store.meta()["campaign_id"]
    finally:
        store.close()
    assert len(trials) == len(requests) and statuses == ["done"] * len(requests)
    for (request_path, measured_path), trial in zip(requests, trials):
        req = read_request(request_path)
        seen = scipy.io.loadmat(echo / f"{req.request_id}.echo.mat", squeeze_me=True)
        # what Octave read is what gpff wrote
        assert seen["request_id"] == req.request_id and seen["campaign_id"] == req.campaign_id == campaign_id
        assert seen["ts"] == req.ts and seen["n_samples"] == req.n_samples
        np.testing.assert_array_equal(np.atleast_1d(seen["position"]), req.position)
        np.testing.assert_array_equal(seen["reference"], req.reference)
        np.testing.assert_array_equal(seen["feedforward"], req.feedforward)
        # what Octave wrote is the known machine's error, and ingest stored exactly that
        meas = read_measurement(measured_path, req, expected_unit="m")
        expected = _machine_error(req.position, req.reference, req.feedforward, req.ts)
        np.testing.assert_allclose(meas.error, expected, rtol=0, atol=1e-12 * np.max(np.abs(expected)))
        np.testing.assert_array_equal(trial.position, req.position)
        np.testing.assert_array_equal(trial.feedforward, req.feedforward)
        np.testing.assert_array_equal(trial.error, meas.error)
    rc, out, _ = _gpff("campaign", "status", directory, "--json")
    status = json.loads(out)
    assert rc == 0 and status["finished"] and status["trials"] == 15 and status["pending_requests"] == []

    # the export of the finished campaign passes the Octave hash check; tampering is refused
    export = tmp_path / "model.json"
    assert _gpff("campaign", "export", directory, "--format", "json", "--out", export)[0] == 0
    doc = json.loads(export.read_text(encoding="utf-8"))
    tampered, version2 = tmp_path / "tampered.json", tmp_path / "version2.json"
    bad = json.loads(export.read_text(encoding="utf-8"))
    bad["parameters"][0]["alpha"][0] *= 1.0 + 1e-15
    tampered.write_text(json.dumps(bad, indent=2, ensure_ascii=False), encoding="utf-8")
    version2.write_text(json.dumps({**doc, "schema_version": 2}), encoding="utf-8")
    # floats spelled otherwise than Python's repr (as another JSON writer may): the hash is over their values
    tricky = [1e-05, 1.5e16, 1e16, 123456789012345.6, 0.0001, -0.0, 100.0, 5e-324, 1.7976931348623157e308]
    tricky += [0.1, 2 / 3, 1e22, 9007199254740993.0, 1234567.0, -2.5e-300, 3.0e15, 1e-4 * 3]
    respelled = tmp_path / "respelled.json"
    extra = {**doc, "extra": tricky}
    extra["content_sha256"] = content_hash(extra)
    spelled = "[" + ", ".join(f"{x:.17E}" for x in tricky) + "]"
    respelled.write_text(json.dumps({**extra, "extra": "@"}, indent=3).replace('"@"', spelled), encoding="utf-8")
    assert json.loads(respelled.read_text(encoding="utf-8"))["extra"] == tricky
    canonical = tmp_path / "canonical.txt"
    out = _run_octave(
        octave,
        f"""
        [m, c] = gpff_load_export('{export}');
        f = fopen('{canonical}', 'w'); fwrite(f, c); fclose(f);
        printf('hash %s campaign %s\\n', m.content_sha256, m.campaign_id);
        m2 = gpff_load_export('{respelled}');
        printf('respelled accepted\\n');
        for file = {{'{tampered}', '{version2}'}}
          try, gpff_load_export(file{{1}}); printf('accepted\\n'); catch e, printf('refused: %s\\n', e.message); end
        end
        """,
    )
    assert canonical.read_bytes() == canonical_bytes(doc)
    assert f"hash {doc['content_sha256']} campaign {campaign_id}" in out and "respelled accepted" in out
    lines = [line for line in out.splitlines() if line.startswith(("refused", "accepted"))]
    assert len(lines) == 2 and "content hash mismatch" in lines[0] and "schema_version" in lines[1], out


# ------------------------------------------------------------------------------------------ 2. evaluation
DOMAIN = np.array([[-0.25, 0.25], [-0.1, 0.3]])

#: Campaign kernel specs (every type and variant the configuration accepts), for 2-D positions.
SPECS = {
    "rbf_ard": {"type": "rbf", "length_scale": [0.1, 0.2], "variance": 2.0},
    "matern_0.5": {"type": "matern", "nu": 0.5, "length_scale": 0.15},
    "matern_1.5": {"type": "matern", "nu": 1.5, "length_scale": [0.2, 0.1], "variance": 0.5},
    "matern_2.5": {"type": "matern", "nu": 2.5, "length_scale": 0.2, "variance": 3.0},
    "periodic_on_axis": {
        "type": "on_axes",
        "axes": [1],
        "base": {"type": "periodic", "length_scale": 1.2, "periodicity": 0.13, "variance": 0.5},
    },
    "reflective": {
        "type": "reflective",
        "axes": [0],
        "center": 0.02,
        "base": {"type": "rbf", "length_scale": [0.1, 0.3]},
    },
    "reflective_normalized": {
        "type": "reflective",
        "axes": [0, 1],
        "center": [0.0, 0.1],
        "normalized": True,
        "base": {"type": "matern", "nu": 2.5, "length_scale": 0.2},
    },
    "folded": {"type": "folded", "axes": [1], "center": 0.05, "base": {"type": "rbf", "length_scale": 0.2}},
    "sum_product": {
        "type": "sum",
        "terms": [
            {
                "type": "product",
                "factors": [
                    {
                        "type": "on_axes",
                        "axes": [0],
                        "base": {"type": "periodic", "length_scale": 1.0, "periodicity": 0.1},
                    },
                    {"type": "rbf", "length_scale": [0.3, 0.3], "variance": 0.7},
                ],
            },
            {"type": "on_axes", "axes": [1], "base": {"type": "matern", "nu": 1.5, "length_scale": 0.1}},
            {"type": "folded", "axes": [0], "center": 0.0, "base": {"type": "rbf", "length_scale": 0.05}},
        ],
    },
}


def _kernels() -> dict[str, tuple[skk.Kernel, skk.Kernel]]:
    out = {name: (DEFAULT_KERNELS.build(spec), DEFAULT_KERNELS.build(spec)) for name, spec in SPECS.items()}
    # node types beyond the configuration's: rational_quadratic, exponentiation, dot_product (a
    # non-stationary reflective base, the symmetrised four-term form)
    out["rq_exp_dot"] = (
        skk.RationalQuadratic(length_scale=0.2, alpha=1.5) + skk.Exponentiation(skk.RBF(0.3), 2.0),
        ReflectiveSymmetric(skk.DotProduct(sigma_0=0.3), axes=(1,), center=0.1, normalized=True),
    )
    return out


def _feedforward(kernels: tuple[skk.Kernel, skk.Kernel]) -> PositionDependentFeedforward:
    """Two parameters on seeded 2-D data (15 positions, 3 of them measured three times)."""
    rng = np.random.default_rng(3)
    X = DOMAIN[:, 0] + np.ptp(DOMAIN, axis=1) * rng.uniform(size=(15, 2))
    X = np.vstack([X, X[:3], X[:3]])
    # θ away from zero (a mass and a friction force): near a zero crossing of θ̄ the rounding of the sum
    # Σ k α (terms up to ~1e7 times |θ̄| for a kernel that cannot represent the data) sets the relative error
    Y = np.column_stack([1.0 + 0.3 * np.sin(9 * X[:, 0]) * X[:, 1], 0.5 + 0.2 * np.cos(7 * X[:, 1]) + 0.3 * X[:, 0]])
    Y += 0.01 * rng.standard_normal(Y.shape)
    model = ParameterModel(list(kernels), mean=["constant", "zero"], noise_variance=[1e-4, 2e-4], optimizer=None)
    model.fit(X, Y)
    # x: acceleration (kg); y: Coulomb friction, sign of the velocity (N) (the article's eq. 37)
    basis = Basis((Term(2, axis=0), Term(1, "sign", axis=1)), n_axes=2)
    return PositionDependentFeedforward(model, basis, domain=DOMAIN, ts=1e-3, campaign_id="0123abcd" * 4)


def _assert_close(actual: np.ndarray, expected: np.ndarray, rtol: float, what: str) -> float:
    """|actual − expected| ≤ rtol·|expected| elementwise, with a floor of 1e-11 of the largest |expected|
    (for values crossing zero); returns the largest relative deviation measured."""
    scale = np.maximum(np.abs(expected), 1e-11 * np.max(np.abs(expected)))
    rel = np.abs(actual - expected) / scale
    assert np.all(rel <= rtol), f"{what}: largest relative deviation {rel.max():.3g}"
    return float(rel.max())


def test_octave_evaluates_exports_as_python(octave, tmp_path):
    rng = np.random.default_rng(11)
    positions = DOMAIN[:, 0] + np.ptp(DOMAIN, axis=1) * rng.uniform(size=(200, 2))
    # a sampled two-axis reference: a smooth x stroke, a y stroke with velocity reversals; from p0 the
    # path p0 + r(t) stays inside the domain
    ts, n = 1e-3, 400
    t = np.arange(n) * ts
    reference = np.column_stack([0.05 * (1 - np.cos(np.pi * t / t[-1])), 0.02 * np.sin(2 * np.pi * 3 * t / t[-1])])
    p0 = np.array([-0.1, 0.05])
    names = list(_kernels())
    ff = {}
    for name, kernels in _kernels().items():
        write_json(_feedforward(kernels), tmp_path / f"{name}.json")
        ff[name] = load_json(tmp_path / f"{name}.json")
    scipy.io.savemat(tmp_path / "inputs.mat", {"P": positions, "r": reference, "p0": p0[None, :]})
    cells = "{" + ", ".join(f"'{n}'" for n in names) + "}"
    _run_octave(
        octave,
        f"""
        in = load('{tmp_path / "inputs.mat"}');
        for name = {cells}
          m = gpff_load_export(fullfile('{tmp_path}', [name{{1}} '.json']));
          [o.theta, o.variance] = gpff_theta(m, in.P);
          D = gpff_derivatives(in.r, m.ts, m.max_order);
          o.f_frozen = gpff_feedforward(m, in.p0, D);
          o.f_along = gpff_feedforward(m, in.p0 + in.r, D);
          save(fullfile('{tmp_path}', [name{{1}} '.out.mat']), '-struct', 'o', '-v7');
        end
        """,
    )
    worst = {"theta": 0.0, "variance": 0.0, "f": 0.0}
    for name in names:
        out = scipy.io.loadmat(tmp_path / f"{name}.out.mat")
        mean, std = ff[name].predict(positions, return_std=True)
        worst["theta"] = max(worst["theta"], _assert_close(out["theta"], mean, 1e-10, f"{name} theta"))
        worst["variance"] = max(worst["variance"], _assert_close(out["variance"], std**2, 1e-10, f"{name} variance"))
        feedforward = ff[name].feedforward()
        frozen = feedforward.signal(reference, p0, at=p0)
        along = feedforward.along_trajectory(reference, p0)
        worst["f"] = max(worst["f"], _assert_close(out["f_frozen"], frozen, 1e-10, f"{name} frozen f"))
        worst["f"] = max(worst["f"], _assert_close(out["f_along"], along, 1e-10, f"{name} f along the path"))
    print("largest relative deviations Octave vs Python:", worst)


def test_octave_client_refuses_bad_input_with_clear_messages(octave, tmp_path):
    """A request missing a field, of a newer format version or an unknown unit; a measurement of the wrong shape."""
    n = 5
    good = {
        "kind": "gpff-trial-request",
        "format_version": 1.0,
        "request_id": "abc-s000-t00",
        "ts": 1e-3,
        "n_samples": float(n),
        "signal_shape": np.array([float(n)]),
        "position": np.array([0.1]),
        "reference": np.zeros((n, 1)),
        "feedforward": np.zeros((n, 1)),
        "position_unit": "m",
        "reference_unit": "mm",
        "feedforward_unit": "N",
    }
    cases = {
        "missing": {k: v for k, v in good.items() if k != "feedforward"},
        "version": {**good, "format_version": 2.0},
        "unit": {**good, "reference_unit": "inch"},
        "good": {**good, "reference": np.arange(n, dtype=float)[:, None]},
    }
    for name, fields in cases.items():
        scipy.io.savemat(tmp_path / f"{name}.mat", fields, format="5")
    out = _run_octave(
        octave,
        f"""
        for name = {{'missing', 'version', 'unit'}}
          try, gpff_read_request(fullfile('{tmp_path}', [name{{1}} '.mat'])); printf('accepted\\n');
          catch e, printf('%s: %s\\n', name{{1}}, e.message); end
        end
        r = gpff_read_request(fullfile('{tmp_path}', 'good.mat'));
        printf('reference %s\\n', mat2str(r.reference'));
        try, gpff_write_measurement(fullfile('{tmp_path}', 'm.mat'), r, zeros(4, 1)); printf('accepted\\n');
        catch e, printf('shape: %s\\n', e.message); end
        """,
    )
    assert "accepted" not in out, out
    assert "missing: " in out and "feedforward missing" in out
    assert "version: " in out and "format_version 2 is not supported" in out
    assert "unit: " in out and "unknown length unit 'inch'" in out
    assert "reference [0 0.001 0.002 0.003 0.004]" in out  # mm converted to m
    assert "shape: " in out and "asks for 5 x 1" in out and not (tmp_path / "m.mat").exists()
