zero_velocities()
for b in O.bodies:
    b.state.blockedDOFs = ""
it0 = O.iter
Run.relax_start = it0
Run.relaxing = True
Run.residual = imbalance()
if not Run.residual < TOL:
    O.run(MAX_STEPS, True)
Run.relaxing = False
