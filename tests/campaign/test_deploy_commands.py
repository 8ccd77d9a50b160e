"""``gpff campaign feedforward`` and ``gpff campaign export``: a campaign's learned θ(p) for a new task, and for
a real-time target; bad input ends in one line and exit status 2.

The campaign of the template (a beam, θ = [k_fa (kg), k_fs (kg s²)] over one position axis in
[-0.25, 0.25] m, reference.ts = 1 ms) gets its GP data by appending estimates, so no trial runs.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from gpff.campaign.engine import Campaign
from gpff.export import load_json

POSITIONS = np.repeat([-0.24, -0.15, -0.05, 0.0, 0.08, 0.17, 0.24], 3)  # three estimates per position
_NOISE = np.random.default_rng(11).standard_normal((POSITIONS.size, 2)) * [1e-5, 3e-8]
ESTIMATES = np.column_stack([0.157 + 1e-3 * POSITIONS, 3e-5 * np.cos(12 * POSITIONS) - 1e-5]) + _NOISE
TS = 1e-3


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """One campaign for the module: the commands tested here only read it."""
    from gpff.cli import main

    tmp = tmp_path_factory.mktemp("learned")
    template = (Path(__file__).parent / "data" / "small-campaign.toml").read_text(encoding="utf-8")
    machine = '\n[machine]\nkind = "beam"\nnoise_std = 1e-9\n'  # as the other campaign tests' template
    (tmp / "campaign.toml").write_text(template + machine, encoding="utf-8")
    directory = tmp / "c"
    assert main(["campaign", "init", str(directory), "--config", str(tmp / "campaign.toml")]) == 0
    np.savez(tmp / "est.npz", positions=POSITIONS[:, None], estimates=ESTIMATES)
    assert main(["campaign", "append", str(directory), str(tmp / "est.npz")]) == 0
    return directory


def _reference() -> np.ndarray:
    t = np.arange(400) * TS
    return 2e-3 * (1 - np.cos(np.pi * t / t[-1])) / 2  # a 2 mm move, m


def _read(path):
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".csv"])
def test_feedforward_of_a_new_task(learned, tmp_path, gpff, suffix):
    r = _reference()
    ref_file = tmp_path / f"ref{suffix}"
    if suffix == ".npz":
        np.savez(ref_file, ts=TS, reference=r * 1e3, reference_unit="mm")
    elif suffix == ".mat":
        import scipy.io

        scipy.io.savemat(ref_file, {"ts": TS, "reference": (r * 1e6)[:, None], "reference_unit": "um"})
    else:
        ref_file.write_text(
            "# kind: gpff-reference\n# ts: 0.001\n# reference_unit: m\nreference\n"
            + "".join(f"{float(x)!r}\n" for x in r),
            encoding="utf-8",
        )
    out = tmp_path / "ff.npz"
    rc, stdout, err = gpff(
        "campaign", "feedforward", learned, "--reference", ref_file, "--position", "0.1", "--out", out
    )
    assert rc == 0, err
    assert "frozen at start" in stdout
    got = _read(out)
    with Campaign.open(learned, readonly=True) as c:
        ff = c.feedforward()
        # the reference as read (mm or um to m rounds; the snap column's four differences magnify that)
        expected = ff.signal(got["reference"], [0.1])
        band = ff.bounds(got["reference"], [0.1])
        campaign_id = c.campaign_id
    np.testing.assert_allclose(got["feedforward"], expected, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(got["feedforward_std"], band.std, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(got["reference"], r, rtol=1e-12)
    assert str(got["kind"]) == "gpff-feedforward" and str(got["campaign_id"]) == campaign_id
    assert str(got["feedforward_unit"]) == "N" and float(got["ts"]) == TS


def test_feedforward_along_the_trajectory(learned, tmp_path, gpff):
    r = _reference()
    np.savez(tmp_path / "ref.npz", ts=TS, reference=r, reference_unit="m")
    out = tmp_path / "ff.csv"
    args = ("campaign", "feedforward", learned, "--reference", tmp_path / "ref.npz", "--position", "-0.2")
    rc, stdout, err = gpff(*args, "--out", out, "--along")
    assert rc == 0 and "along the trajectory" in stdout, err
    lines = [ln for ln in out.read_text(encoding="utf-8").splitlines() if not ln.startswith("#")]
    assert lines[0].split(",") == ["reference", "feedforward", "feedforward_std"]
    values = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    with Campaign.open(learned, readonly=True) as c:
        np.testing.assert_allclose(values[:, 1], c.feedforward().along_trajectory(r, [-0.2]), rtol=1e-12, atol=1e-18)
    rc, _, err = gpff(*args, "--out", tmp_path / "end.npz", "--at", "end")
    assert rc == 0, err
    assert float(_read(tmp_path / "end.npz")["theta_position"][0]) == pytest.approx(-0.2 + r[-1], abs=1e-15)


@pytest.mark.parametrize(
    ("fields", "position", "words"),
    [
        ({"ts": TS, "reference_unit": "m"}, "0.3", ["outside the domain"]),
        ({"ts": 2e-3, "reference_unit": "m"}, "0.0", ["ts = 0.002 s differs from the campaign's reference.ts"]),
        ({"ts": TS, "reference_unit": "inch"}, "0.0", ["reference_unit"]),
        ({"ts": TS}, "0.0", ["missing text field 'reference_unit'"]),
        ({"ts": TS, "reference_unit": "m", "nan": True}, "0.0", ["reference"]),
        ({"ts": TS, "reference_unit": "m", "columns": 2}, "0.0", ["shape"]),
        ({"ts": TS, "reference_unit": "m"}, "0.0,0.1", ["--position must be 1"]),
        ({"ts": TS, "reference_unit": "m"}, "abc", ["--position must be 1"]),
    ],
    ids=["outside", "ts", "unit", "no-unit", "nan", "two-axes", "two-coordinates", "not-a-number"],
)
def test_feedforward_bad_input(learned, tmp_path, gpff, user_error, fields, position, words):
    r = _reference()
    if fields.pop("nan", False):
        r[10] = np.nan
    n_cols = fields.pop("columns", 1)
    np.savez(tmp_path / "ref.npz", reference=np.column_stack([r] * n_cols) if n_cols > 1 else r, **fields)
    out = tmp_path / "ff.npz"
    rc, _, err = gpff(
        "campaign", "feedforward", learned, "--reference", tmp_path / "ref.npz", "--position", position, "--out", out
    )
    user_error(rc, err, *words)
    assert not out.exists()


def test_no_estimates_no_feedforward(tmp_path, campaign_config, gpff, user_error):
    directory = tmp_path / "empty"
    assert gpff("campaign", "init", directory, "--config", campaign_config())[0] == 0
    rc, _, err = gpff("campaign", "export", directory, "--format", "json", "--out", tmp_path / "m.json")
    user_error(rc, err, "no estimates yet")


def test_export_json_and_c(learned, tmp_path, gpff, user_error):
    rc, stdout, err = gpff("campaign", "export", learned, "--format", "json", "--out", tmp_path / "m.json")
    assert rc == 0, err
    exported = load_json(stdout.strip())
    q = np.linspace(-0.25, 0.25, 101)[:, None]
    with Campaign.open(learned, readonly=True) as c:
        mean, std = c.parameter_model().predict(q, return_std=True)
        assert exported.campaign_id == c.campaign_id
    mean_e, std_e = exported.predict(q, return_std=True)
    np.testing.assert_allclose(mean_e, mean, rtol=1e-12)
    np.testing.assert_allclose(std_e, std, rtol=1e-12, atol=1e-12 * float(np.max(std)))
    rc, _, err = gpff("campaign", "export", learned, "--format", "json", "--out", tmp_path / "m.json")
    user_error(rc, err, "already exists")
    rc, stdout, err = gpff(
        "campaign", "export", learned, "--format", "c", "--out", tmp_path / "beam", "--prefix", "beam"
    )
    assert rc == 0, err
    header, source = stdout.split()
    assert header.endswith("beam.h") and source.endswith("beam.c")
    gcc = shutil.which("gcc") or "gcc"
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "-o", str(tmp_path / "beam.o")]
    proc = subprocess.run([gcc, *flags, source], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and not proc.stderr, proc.stderr
    rc, _, err = gpff("campaign", "export", learned, "--format", "c", "--out", tmp_path / "x", "--prefix", "1x")
    user_error(rc, err, "prefix must be a C identifier")
