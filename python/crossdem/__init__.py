"""crossdem from Python: packings, their moduli and the cross-validation against LAMMPS,
LIGGGHTS and YADE, with numpy arrays in and out.

Every function runs the command line's own code (``crossdem moduli``, ``prepare``,
``validate``): the same defaults, the same checks, the same messages and the same numbers, bit
for bit. Results are the dicts of the command's JSON (``crossdem.moduli.v1``,
``crossdem.verdict.v1``). SI units; stress and strain compression positive.

Errors: bad input raises ``ValueError`` with the command's message; a result that is a failure
(a relaxation that did not converge: the command's exit 1) raises ``crossdem.Failed``, with the
result in its ``result`` attribute; any other failure ``crossdem.CrossdemError``. Long calls
release the GIL, stop at Ctrl-C (``KeyboardInterrupt``), and are silent unless ``progress`` is a
callable, called about once a second as ``progress(command, seconds_so_far)``.
"""

import json
import os
import tempfile

import numpy as np

from . import _native

__all__ = [
    "Packing",
    "read_packing",
    "write_packing",
    "moduli",
    "stiffness",
    "prepare",
    "validate",
    "CrossdemError",
    "Failed",
]

CrossdemError = _native.CrossdemError


class Failed(_native.Failed):
    """The command ran and its result is a failure; ``result`` holds the result (a dict)."""

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result


class Packing:
    """Spheres in a periodic cell.

    positions: (N, 3) float array, m; radii: (N,) float array, m; cell: (3, 3) float array whose
    rows are the cell vectors a, b, c, m; ids: (N,) positive unique integers (1..N by default);
    meta: the sidecar's other keys (a dict, kept when the packing is written).
    """

    def __init__(self, positions, radii, cell, ids=None, meta=None):
        self.positions = np.array(positions, dtype=np.float64).reshape(-1, 3)
        self.radii = np.array(radii, dtype=np.float64).reshape(-1)
        cell = np.array(cell, dtype=np.float64)
        self.cell = np.diag(cell) if cell.shape == (3,) else cell.reshape(3, 3)
        n = len(self.positions)
        if ids is None:
            ids = np.arange(1, n + 1)
        self.ids = np.array(ids, dtype=np.uint64).reshape(-1)
        self.meta = dict(meta or {})
        if len(self.radii) != n or len(self.ids) != n:
            raise ValueError(
                f"packing: {n} positions, {len(self.radii)} radii and {len(self.ids)} ids: "
                "one of each per grain"
            )

    def __len__(self):
        return len(self.positions)

    def __repr__(self):
        return f"Packing({len(self)} grains, cell volume {abs(np.linalg.det(self.cell)):.4e} m^3)"

    def _columns(self):
        return (
            [int(i) for i in self.ids],
            self.positions.tolist(),
            self.radii.tolist(),
            self.cell.tolist(),
            json.dumps(self.meta),
        )


def read_packing(path):
    """Read a packing file (every format the command line reads)."""
    ids, pos, radii, cell, meta = _native.read_packing(os.fspath(path))
    return Packing(pos, radii, cell, ids=ids, meta=json.loads(meta))


def write_packing(packing, path):
    """Write ``packing`` as ``NAME.csv`` + ``NAME.json`` at ``path`` (checked first, as a file
    would be read: nothing is written where it is refused)."""
    _native.write_packing(packing._columns(), os.fspath(path))


def _flag(name, value):
    """A keyword argument as the command's flag(s): True -> --name, False/None -> nothing."""
    flag = "--" + name.replace("_", "-")
    if value is None or value is False:
        return []
    if value is True:
        return [flag]
    if isinstance(value, float):
        return [flag, repr(value)]  # the shortest text that reads back to the same double
    if isinstance(value, (list, tuple)):
        return [flag, ",".join(str(v) for v in value)]
    return [flag, os.fspath(value) if isinstance(value, os.PathLike) else str(value)]


def _flags(**kwargs):
    out = []
    for k, v in kwargs.items():
        out += _flag(k, v)
    return out


def _test_flags(alpha, friction, strain, tol):
    """The keywords ``moduli`` and ``validate`` share, as the flags' values: the law's ``alpha``
    and ``friction``, the strain (a float or "auto") and the stopping tolerance."""
    return dict(
        alpha=float(alpha),
        friction=float(friction),
        strain=strain if isinstance(strain, str) else float(strain),
        tol=float(tol),
    )


class _PackingPath:
    """A packing argument as a file path: a path as given, a Packing written to a scratch
    folder (removed afterwards)."""

    def __init__(self, packing):
        self.packing = packing
        self.tmp = None

    def __enter__(self):
        if isinstance(self.packing, Packing):
            self.tmp = tempfile.TemporaryDirectory(prefix="crossdem-")
            path = os.path.join(self.tmp.name, "packing.csv")
            write_packing(self.packing, path)
            return path
        return os.fspath(self.packing)

    def __exit__(self, *exc):
        if self.tmp is not None:
            self.tmp.cleanup()


def moduli(
    packing,
    alpha=1.0,
    friction=0.3,
    relax="exact",
    strain="auto",
    damping="local:0.7",
    tol=1e-8,
    max_steps=2_000_000,
    dt_factor=0.5,
    linearity=True,
    threads=None,
    progress=None,
):
    """The three small-strain tests (uniaxial, pure shear, biaxial) on a static packing (a
    Packing or a packing file): ``crossdem moduli`` with these flags, its JSON as a dict.

    relax: "exact" (the linear response; the default here), "auto", "damped" or "fire";
    strain: a float or "auto". The material is the command's default (glass, the paper's); the
    law is Hertz-Mindlin with ``alpha`` and ``friction``.
    """
    with _PackingPath(packing) as path:
        flags = _flags(
            packing=path,
            **_test_flags(alpha, friction, strain, tol),
            relax=relax,
            damping=damping,
            max_steps=int(max_steps),
            dt_factor=float(dt_factor),
            no_linearity=not linearity,
            threads=threads,
        )
        text, why = _native.moduli(flags, progress)
    result = json.loads(text)
    if why:
        raise Failed("; ".join(why), result)
    return result


def stiffness(packing, alpha=1.0, friction=0.3, strain="auto", threads=None, progress=None):
    """The exact 6x6 stiffness tensors in Voigt order (xx, yy, zz, yz, xz, xy; tensor strain,
    compression positive, Pa): a dict with ``affine`` and ``relaxed`` (numpy arrays), their
    ``K`` and ``G``, and the rest of the ``stiffness`` block of ``moduli(relax="exact")``."""
    result = moduli(
        packing, alpha=alpha, friction=friction, relax="exact", strain=strain, threads=threads,
        progress=progress,
    )
    block = dict(result["stiffness"])
    for key in ("affine", "relaxed"):
        block[key + "_moduli"] = block[key]["moduli"]
        block[key + "_K"] = block[key]["K"]
        block[key + "_G"] = block[key]["G"]
        block[key] = np.array(block[key]["C"], dtype=np.float64)
    return block


def prepare(
    n, pressure, method="fire", seed=1, out=None, config=None, checkpoint_every=None,
    progress=None,
):
    """A static frictionless packing of ``n`` grains at ``pressure`` (Pa): ``crossdem prepare``
    (method "fire" or "servo"). ``out``: the folder to keep (and resume) the preparation in; by
    default a scratch folder, removed afterwards."""
    tmp = None if out is not None else tempfile.TemporaryDirectory(prefix="crossdem-prepare-")
    try:
        flags = _flags(
            n=int(n),
            pressure=float(pressure),
            seed=int(seed),
            method=method,
            out=out if out is not None else tmp.name,
            config=config,
            checkpoint_every=checkpoint_every,
        )
        return read_packing(_native.prepare(flags, progress))
    finally:
        if tmp is not None:
            tmp.cleanup()


def validate(
    packing=None,
    codes=("lammps", "liggghts", "yade"),
    alpha=1.0,
    friction=0.3,
    strain="auto",
    tol=1e-8,
    timeout=1800.0,
    np=1,
    out=None,
    progress=None,
):
    """crossdem and the reference codes on one packing (a Packing, a packing file, or None for
    the command's 250-grain demonstration packing): ``crossdem validate``, its report.json as a
    dict (``crossdem.verdict.v1``; a failed check is in the dict, not raised). ``codes``: a
    list, "all" (every installed code) or "none". ``out``: the folder for the runs and reports
    (report.md, report.html, each code's run directory); by default a scratch folder, removed
    afterwards."""
    tmp = None if out is not None else tempfile.TemporaryDirectory(prefix="crossdem-validate-")
    folder = out if out is not None else tmp.name
    try:
        with _PackingPath(packing) if packing is not None else _NoPacking() as path:
            flags = _flags(
                packing=path,
                codes=codes,
                **_test_flags(alpha, friction, strain, tol),
                timeout=float(timeout),
                np=int(np),
                out=folder,
            )
            _native.validate(flags, progress)
        report = os.path.join(folder, "report.json")
        if not os.path.exists(report):  # codes="none": crossdem alone, nothing compared
            with open(os.path.join(folder, "crossdem.json")) as f:
                return {"crossdem": json.load(f)}
        with open(report) as f:
            return json.load(f)
    finally:
        if tmp is not None:
            tmp.cleanup()


class _NoPacking:
    def __enter__(self):
        return None

    def __exit__(self, *exc):
        pass
