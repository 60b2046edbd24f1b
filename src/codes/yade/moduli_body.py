
# ---------------------------------------------------------------------------------------------
# Everything below is the same for every packing; only the parameter block above changes.
# ---------------------------------------------------------------------------------------------
import csv
import json
import time

import numpy

# What each test strains, as a symmetric tensor (tensor strain, compression positive).
TESTS = {
    "uniaxial": ((STRAIN, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)),
    "pure_shear": ((0.0, STRAIN, 0.0), (STRAIN, 0.0, 0.0), (0.0, 0.0, 0.0)),
    "biaxial": ((-STRAIN, 0.0, 0.0), (0.0, STRAIN, 0.0), (0.0, 0.0, 0.0)),
}
SIGNS = (("plus", 1.0), ("minus", -1.0))
# alpha enters through kso (see the parameter block): only needed when the tangential law is on.
SCALE_KSO = ALPHA != 1.0 and FRICTION_ANGLE > 0.0
# The torque balance is part of the stopping rule only when contacts carry tangential forces.
FRICTIONAL = ALPHA > 0.0 and FRICTION_ANGLE > 0.0


def read_packing():
    """The grains (x, y, z, r) in file order (body id k = row k) and the cell matrix (columns)."""
    grains = []
    with open("packing.csv", newline="") as f:
        for row in csv.DictReader(f):
            row = {k.strip(): v.strip() for k, v in row.items() if k is not None}
            if not row.get("id"):
                continue
            grains.append((float(row["x"]), float(row["y"]), float(row["z"]), float(row["r"])))
    with open("packing.json") as f:
        side = json.load(f)
    if "L" in side:
        lx, ly, lz = (float(v) for v in side["L"])
        cell = Matrix3(lx, 0, 0, 0, ly, 0, 0, 0, lz)
    else:
        a, b, c = ([float(v) for v in vec] for vec in side["h"])
        # packing.json lists the cell vectors as rows; O.cell.hSize has them as columns.
        cell = Matrix3(a[0], b[0], c[0], a[1], b[1], c[1], a[2], b[2], c[2])
    return grains, cell


GRAINS, CELL = read_packing()


class Run:
    """Book-keeping of the scene being run (reset by build_scene)."""

    relaxing = False
    relax_start = 0
    n_real = -1
    scaled = set()
    scaled_new = 0
    missed = 0
    residual = float("inf")
    residual_force = float("inf")
    residual_torque = float("inf")
    next_torque_check = 0


def build_scene():
    """A fresh scene in the reference state: positions as given, zero velocities, every DOF blocked."""
    O.reset()
    O.periodic = True
    O.cell.hSize = CELL
    mat = O.materials.append(
        FrictMat(young=YOUNG, poisson=POISSON, frictionAngle=FRICTION_ANGLE, density=DENSITY)
    )
    for x, y, z, r in GRAINS:
        b = utils.sphere((x, y, z), r, material=mat)
        b.state.blockedDOFs = "xyzXYZ"
        O.bodies.append(b)
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=SKIN),
        InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=AVOID_GRANULAR_RATCHETING)],
            [Ip2_FrictMat_FrictMat_MindlinPhys()],
            [Law2_ScGeom_MindlinPhys_Mindlin()],
        ),
        # After the contact law, before the integrator: alpha for new contacts, stopping rule.
        PyRunner(iterPeriod=1, initRun=True, command="each_step()"),
        NewtonIntegrator(damping=DAMPING),
    ]
    O.dt = DT
    Run.relaxing = False
    Run.n_real = -1
    Run.scaled = set()
    Run.scaled_new = 0
    Run.missed = 0
    Run.residual = float("inf")
    Run.residual_force = float("inf")
    Run.residual_torque = float("inf")
    Run.next_torque_check = 0


def scale_new_contacts():
    """k_t = alpha 8 G* sqrt(R* delta): multiply kso of every contact made real since the last call.

    A contact made real in this very step already carries one shear increment computed with the
    unscaled kso: redo that increment with the scaled one (and the Coulomb cap)."""
    for i in O.interactions:
        if not i.isReal:
            continue
        key = (i.id1, i.id2, i.iterMadeReal)
        if key in Run.scaled:
            continue
        Run.scaled.add(key)
        p = i.phys
        p.kso = ALPHA * p.kso
        if i.iterMadeReal == O.iter:
            g = i.geom
            v = g.incidentVel(i, AVOID_GRANULAR_RATCHETING)
            vs = v - g.normal.dot(v) * g.normal
            fs = -p.kso * math.sqrt(g.penetrationDepth) * O.dt * vs
            cap = p.normalForce.norm() * p.tangensOfFrictionAngle
            if fs.norm() > cap:
                fs = fs * (cap / fs.norm())
            p.shearElastic = fs
            p.shearForce = fs
            if i.iterMadeReal > 0:
                Run.scaled_new += 1
        else:
            Run.missed += 1
    Run.n_real = O.interactions.countReal()


def torque_ratio():
    """mean |torque| / (mean contact force x mean radius), crossdem's rotational imbalance."""
    n = len(O.bodies)
    tsum = sum(O.forces.t(b.id).norm() for b in O.bodies)
    rsum = sum(b.shape.radius for b in O.bodies)
    fsum, k = 0.0, 0
    for i in O.interactions:
        if i.isReal:
            fsum += (i.phys.normalForce + i.phys.shearForce).norm()
            k += 1
    if k == 0 or fsum == 0.0:
        return float("inf")
    return (tsum / n) / ((fsum / k) * (rsum / n))


def imbalance():
    """Force-imbalance ratio utils.unbalancedForce() (mean |net force| / mean contact force), with
    the torque ratio folded in as a maximum for a frictional law (as crossdem does)."""
    uf = utils.unbalancedForce()
    Run.residual_force = uf
    if not (uf < TOL) or not FRICTIONAL:
        return uf
    # The torque sum is a Python loop: once the forces balance, look at it every 10 steps (in
    # between, the last torque ratio stands; it was >= TOL, or the run would have stopped).
    if O.iter >= Run.next_torque_check:
        Run.next_torque_check = O.iter + 10
        Run.residual_torque = torque_ratio()
    return max(uf, Run.residual_torque)


def final_imbalance():
    """The imbalance of the forces the last step computed, torque included for a frictional law."""
    Run.residual_force = utils.unbalancedForce()
    Run.residual_torque = torque_ratio() if FRICTIONAL else 0.0
    return max(Run.residual_force, Run.residual_torque)


def each_step():
    if SCALE_KSO and O.interactions.countReal() != Run.n_real:
        scale_new_contacts()
    if Run.relaxing:
        Run.residual = imbalance()
        if Run.residual < TOL:
            O.pause()
        elif O.iter > Run.relax_start and (O.iter - Run.relax_start) % 50000 == 0:
            print("  relaxing: %d steps, imbalance %.3g" % (O.iter - Run.relax_start, Run.residual),
                  flush=True)


def stress():
    """Love-Weber stress (1/V) sum f (x) d, f the force on body 2 from body 1 and d the branch
    vector from 1 to 2 (normal x (r1 + r2 - delta): the geometry the forces were computed from),
    compression positive, NOT symmetrised; also -utils.getStress() (tension positive in YADE)."""
    s = numpy.zeros((3, 3))
    for i in O.interactions:
        if not i.isReal:
            continue
        g, p = i.geom, i.phys
        f = p.normalForce + p.shearForce
        ln = O.bodies[i.id1].shape.radius + O.bodies[i.id2].shape.radius - g.penetrationDepth
        for a in range(3):
            for b in range(3):
                s[a, b] += f[a] * g.normal[b] * ln
    s /= O.cell.volume
    ys = utils.getStress()
    return s, numpy.array([[-ys[a, b] for b in range(3)] for a in range(3)])


def branch_error():
    """Largest | |x2 + h cellDist - x1| - (r1 + r2 - delta) | / (r1 + r2) over contacts: checks that
    the branch vectors from positions and from the contact geometry agree."""
    worst = 0.0
    h = O.cell.hSize
    for i in O.interactions:
        if not i.isReal:
            continue
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        cd = i.cellDist
        d = b2.state.pos + h * Vector3(cd[0], cd[1], cd[2]) - b1.state.pos
        rr = b1.shape.radius + b2.shape.radius
        worst = max(worst, abs(d.norm() - (rr - i.geom.penetrationDepth)) / rr)
    return worst


def contact_census():
    """Touching pairs (real interactions with positive overlap), sliding ones, |F_t| / |F_n| sums."""
    pairs, sliding, ft, fn = [], 0, 0.0, 0.0
    for i in O.interactions:
        if i.isReal and i.geom.penetrationDepth > 0:
            pairs.append((min(i.id1, i.id2), max(i.id1, i.id2)))
            sliding += 1 if i.phys.isSliding else 0
            ft += i.phys.shearForce.norm()
            fn += i.phys.normalForce.norm()
    return sorted(pairs), sliding, (ft / fn if fn > 0 else 0.0)


def zero_velocities():
    for b in O.bodies:
        b.state.vel = Vector3(0, 0, 0)
        b.state.angVel = Vector3(0, 0, 0)


def affine_velocity_gradient(eps, sign):
    """velGrad with (I + velGrad dt)^n = I - sign eps, n = AFFINE_STEPS: YADE moves the cell by
    hSize += dt velGrad hSize each step and the grains with the same homogeneous velocity field,
    so after n steps both are mapped exactly by the deformation gradient F = I - sign eps."""
    lam, q = numpy.linalg.eigh(numpy.array(eps))
    g = numpy.expm1(numpy.log1p(-sign * lam) / AFFINE_STEPS)
    l = q @ numpy.diag(g) @ q.T / DT
    return Matrix3(*[float(l[a, b]) for a in range(3) for b in range(3)])


def fmt(values):
    return " ".join("%.17g" % float(v) for v in values)


def tensor(t):
    return fmt(t[a, b] for a in range(3) for b in range(3))


# ---- 1. the reference state ------------------------------------------------------------------
t0 = time.time()
build_scene()
O.step()  # contacts detected, forces of the reference positions, tangential springs at zero
ref_stress, ref_getstress = stress()
ref_pairs, _, _ = contact_census()
with open("contacts.txt", "w") as f:
    f.write("# touching pairs of the reference state: body ids (= 0-based packing rows) i < j\n")
    for a, b in ref_pairs:
        f.write("%d %d\n" % (a, b))
with open("reference.txt", "w") as f:
    f.write("# crossdem yade reference state; stress in Pa, compression positive, row-major\n")
    f.write("version %s\n" % yade.config.version)
    f.write("n %d\n" % len(O.bodies))
    f.write("contacts %d\n" % len(ref_pairs))
    f.write("volume %s\n" % fmt([O.cell.volume]))
    f.write("stress %s\n" % tensor(ref_stress))
    f.write("getstress %s\n" % tensor(ref_getstress))
    f.write("branch_error %s\n" % fmt([branch_error()]))
    f.write("wall_s %s\n" % fmt([time.time() - t0]))
print("reference: %d grains, %d contacts, pressure %.6g Pa"
      % (len(O.bodies), len(ref_pairs), numpy.trace(ref_stress) / 3), flush=True)

# ---- 2. the tests ----------------------------------------------------------------------------
h0 = numpy.array([[CELL[a, b] for b in range(3)] for a in range(3)])
for test, eps in TESTS.items():
    for sign_name, sign in SIGNS:
        t0 = time.time()
        build_scene()
        O.step()  # the reference state again, from scratch
        again, _ = stress()
        repeat_error = float(numpy.abs(again - ref_stress).max() / numpy.abs(ref_stress).max())
        x0 = [numpy.array(b.state.pos) for b in O.bodies]
        # Affine strain with affine velocities: every DOF stays blocked, so the grains move only
        # with the cell's velocity field and the tangential springs load from v_rel dt.
        O.cell.velGrad = affine_velocity_gradient(eps, sign)
        O.run(AFFINE_STEPS, True)
        O.cell.velGrad = Matrix3.Zero
        O.step()  # velocities back to zero; forces of the strained state (the affine forces)
        f_def = numpy.eye(3) - sign * numpy.array(eps)
        hs = numpy.array([[O.cell.hSize[a, b] for b in range(3)] for a in range(3)])
        cell_error = float(numpy.abs(hs - f_def @ h0).max() / numpy.abs(h0).max())
        pos_error = max(
            float(numpy.abs(numpy.array(b.state.pos) - f_def @ x).max()) for b, x in zip(O.bodies, x0)
        ) / float(numpy.abs(h0).max())
        aff_stress, aff_getstress = stress()
        aff_pairs, aff_sliding, aff_shear_ratio = contact_census()
        # Relaxation at fixed cell: damped dynamics until the imbalance ratio is below TOL.
        t1 = time.time()
        # <relax.py>
        steps = O.iter - it0
        Run.residual = final_imbalance()
        relax_wall = time.time() - t1
        rel_stress, rel_getstress = stress()
        rel_pairs, rel_sliding, _ = contact_census()
        converged = Run.residual < TOL
        if SCALE_KSO:
            scale_new_contacts()  # none may be left unscaled: counted in alpha_missed
        with open("%s_%s.txt" % (test, sign_name), "w") as f:
            f.write("# crossdem yade %s, sign %+d; stresses in Pa, compression positive, row-major\n"
                    % (test, int(sign)))
            f.write("affine_stress %s\n" % tensor(aff_stress))
            f.write("affine_getstress %s\n" % tensor(aff_getstress))
            f.write("relaxed_stress %s\n" % tensor(rel_stress))
            f.write("relaxed_getstress %s\n" % tensor(rel_getstress))
            f.write("relax_steps %d\n" % steps)
            f.write("converged %d\n" % (1 if converged else 0))
            f.write("residual %s\n" % fmt([Run.residual]))
            f.write("residual_force %s\n" % fmt([Run.residual_force]))
            f.write("residual_torque %s\n" % fmt([Run.residual_torque]))
            f.write("wall_s %s\n" % fmt([time.time() - t0]))
            f.write("relax_wall_s %s\n" % fmt([relax_wall]))
            f.write("affine_contacts %d\n" % len(aff_pairs))
            f.write("relaxed_contacts %d\n" % len(rel_pairs))
            f.write("affine_sliding %d\n" % aff_sliding)
            f.write("relaxed_sliding %d\n" % rel_sliding)
            f.write("affine_shear_ratio %s\n" % fmt([aff_shear_ratio]))
            f.write("affine_cell_error %s\n" % fmt([cell_error]))
            f.write("affine_position_error %s\n" % fmt([pos_error]))
            f.write("reference_repeat_error %s\n" % fmt([repeat_error]))
            f.write("alpha_new_contacts %d\n" % Run.scaled_new)
            f.write("alpha_missed %d\n" % Run.missed)
        print("%s %s: affine dsigma_xx %.6g Pa, relaxed in %d steps (%s), residual %.3g, %.2f s"
              % (test, sign_name, aff_stress[0, 0] - ref_stress[0, 0], steps,
                 "converged" if converged else "NOT converged", Run.residual, time.time() - t0),
              flush=True)
print("done", flush=True)
