"""The Python module against the command line: the same numbers bit for bit, the same messages,
and the module's own promises (numpy arrays, Ctrl-C, the GIL released, silent by default)."""

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import crossdem

# Keys whose values are wall-clock times or the packing's file name: everything else must be the
# same bit for bit.
NOT_COMPARED = {"wall_s", "factor_s", "packing"}


def assert_same_numbers(a, b, where="result"):
    """Every number in a equals the one in b exactly (floats compared as doubles, no tolerance)."""
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, f"{where}: {a!r} vs {b!r}"
    if isinstance(a, dict):
        assert a.keys() == b.keys(), f"{where}: keys {sorted(a)} vs {sorted(b)}"
        for k in a:
            if k not in NOT_COMPARED:
                assert_same_numbers(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), f"{where}: lengths"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same_numbers(x, y, f"{where}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


def count_numbers(v):
    if isinstance(v, dict):
        return sum(count_numbers(x) for k, x in v.items() if k not in NOT_COMPARED)
    if isinstance(v, list):
        return sum(count_numbers(x) for x in v)
    return int(isinstance(v, (int, float)) and not isinstance(v, bool))


@pytest.mark.parametrize(
    "flags,kwargs",
    [
        (["--relax", "exact"], dict(relax="exact")),
        (["--relax", "exact", "--alpha", "0.5", "--friction", "0.1"], dict(relax="exact", alpha=0.5, friction=0.1)),
    ],
)
def test_moduli_is_the_command_bit_for_bit(run_cli, random500, flags, kwargs):
    cli = json.loads(run_cli("moduli", "--packing", random500, *flags).stdout)
    from_path = crossdem.moduli(random500, **kwargs)
    from_memory = crossdem.moduli(crossdem.read_packing(random500), **kwargs)
    assert count_numbers(cli) > 100
    assert_same_numbers(cli, from_path)
    assert_same_numbers(cli, from_memory)
    assert cli["schema"] == from_path["schema"] == "crossdem.moduli.v1"


def test_dynamic_relaxation_is_the_command_bit_for_bit(run_cli, fcc):
    flags = ["--relax", "fire", "--strain", "1e-6", "--no-linearity", "--threads", "2"]
    cli = json.loads(run_cli("moduli", "--packing", fcc, *flags).stdout)
    py = crossdem.moduli(fcc, relax="fire", strain=1e-6, linearity=False, threads=2)
    assert_same_numbers(cli, py)


def test_packings_read_and_write_exactly(tmp_path, random500):
    p = crossdem.read_packing(random500)
    assert p.positions.shape == (500, 3) and p.positions.dtype == np.float64
    assert p.radii.shape == (500,) and p.cell.shape == (3, 3) and p.ids.shape == (500,)
    crossdem.write_packing(p, tmp_path / "copy.csv")
    q = crossdem.read_packing(tmp_path / "copy.csv")
    assert np.array_equal(p.positions, q.positions) and np.array_equal(p.radii, q.radii)
    assert np.array_equal(p.cell, q.cell) and np.array_equal(p.ids, q.ids)
    assert q.meta == p.meta


def test_a_packing_made_in_python_is_checked_like_a_file(tmp_path):
    cell = np.eye(3) * 1e-3
    good = crossdem.Packing([[1e-4, 1e-4, 1e-4], [5e-4, 5e-4, 5e-4]], [1e-4, 1e-4], cell)
    crossdem.write_packing(good, tmp_path / "good.csv")
    assert len(crossdem.read_packing(tmp_path / "good.csv")) == 2
    bad = crossdem.Packing([[1e-4, 1e-4, 1e-4], [5e-4, 5e-4, 5e-4]], [1e-4, -1e-4], cell)
    with pytest.raises(ValueError, match=r"bad.csv:3: field `r`: radius must be > 0"):
        crossdem.write_packing(bad, tmp_path / "bad.csv")
    assert not (tmp_path / "bad.csv").exists(), "nothing written where it is refused"


@pytest.mark.parametrize(
    "flags,call",
    [
        (["--alpha", "-1"], lambda p: crossdem.moduli(p, alpha=-1.0)),
        (["--relax", "slow"], lambda p: crossdem.moduli(p, relax="slow")),
        (["--strain", "big"], lambda p: crossdem.moduli(p, strain="big")),
    ],
)
def test_bad_input_raises_value_error_with_the_commands_message(run_cli, random500, flags, call):
    p = run_cli("moduli", "--packing", random500, *flags, check=False)
    assert p.returncode == 2
    message = p.stderr.strip().splitlines()[-1].removeprefix("crossdem: error: ")
    with pytest.raises(ValueError) as e:
        call(random500)
    assert str(e.value) == message


def test_a_missing_file_raises_value_error_with_the_commands_message(run_cli, tmp_path):
    missing = tmp_path / "missing.csv"
    p = run_cli("moduli", "--packing", missing, check=False)
    message = p.stderr.strip().splitlines()[-1].removeprefix("crossdem: error: ")
    with pytest.raises(ValueError) as e:
        crossdem.read_packing(missing)
    assert str(e.value) == message


def test_stiffness_is_two_voigt_tensors_with_their_moduli(random500):
    s = crossdem.stiffness(random500)
    pressure = crossdem.read_packing(random500).meta["pressure"]
    for key in ("affine", "relaxed"):
        c = s[key]
        assert c.shape == (6, 6) and c.dtype == np.float64
        # Tensor shear strain: C diag(1, 1, 1, 1/2, 1/2, 1/2) is symmetric up to the pre-stress
        # terms, of the order of the pressure (here 4e-3 p against C ~ 6e3 p).
        sym = c @ np.diag([1, 1, 1, 0.5, 0.5, 0.5])
        assert abs(sym - sym.T).max() < 0.1 * pressure < 1e-4 * abs(c).max(), key
        bulk = c[:3, :3].sum() / 9  # K = sum_ab C_aabb / 9
        assert bulk == pytest.approx(s[key + "_K"], rel=1e-12)
    assert 0 < s["relaxed_K"] <= s["affine_K"] and 0 < s["relaxed_G"] < s["affine_G"]
    assert s["voigt_order"] == ["xx", "yy", "zz", "yz", "xz", "xy"]


def test_prepare_is_the_command_bit_for_bit(run_cli, tmp_path):
    run_cli("prepare", "--n", 40, "--pressure", 1e5, "--method", "fire", "--seed", 3, "--out", tmp_path / "cli")
    cli = crossdem.read_packing(tmp_path / "cli" / "packing.csv")
    py = crossdem.prepare(40, 1e5, method="fire", seed=3)
    assert np.array_equal(cli.positions, py.positions) and np.array_equal(cli.radii, py.radii)
    assert np.array_equal(cli.cell, py.cell)
    assert py.meta["pressure"] == cli.meta["pressure"]


def test_progress_goes_to_the_callback_with_the_gil_released():
    calls, ticks, stop = [], [0], threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.01)

    t = threading.Thread(target=count)
    t.start()
    try:
        crossdem.prepare(250, 1e5, method="fire", seed=2, progress=lambda *a: calls.append(a))
    finally:
        stop.set()
        t.join()
    assert calls and calls[0][0] == "prepare" and calls[0][1] >= 1.0, calls
    assert ticks[0] > 50, "another Python thread ran during the call"


def test_an_exception_in_the_callback_stops_the_call():
    def stop(command, seconds):
        raise KeyboardInterrupt

    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        crossdem.prepare(2000, 1e5, method="fire", seed=2, progress=stop)
    assert time.monotonic() - t0 < 5


def test_ctrl_c_interrupts_a_long_call():
    code = "import crossdem\nprint('start', flush=True)\ncrossdem.prepare(2000, 1e5)\nprint('finished')\n"
    p = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    t0 = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=30)
    assert time.monotonic() - t0 < 5, "stopped within seconds of Ctrl-C"
    assert "KeyboardInterrupt" in err and "finished" not in out
    assert p.returncode != 0


def test_silent_by_default(capfd, random500):
    crossdem.moduli(random500)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_validate_returns_the_report(tmp_path, run_cli, fcc):
    # crossdem alone: no code needed; the dict is crossdem's result.
    r = crossdem.validate(fcc, codes="none", out=tmp_path / "alone")
    assert r["crossdem"]["schema"] == "crossdem.moduli.v1"
    with pytest.raises(ValueError, match="--codes"):
        crossdem.validate(fcc, codes="abaqus")


def test_the_readme_python_example_runs(capsys):
    from conftest import ROOT

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- python-example -->\n```python\n", 1)[1].split("\n```", 1)[0]
    exec(compile(block, "README.md", "exec"), {})
    k, *shape = capsys.readouterr().out.split()
    assert float(k) > 0 and "".join(shape) == "(6,6)"
