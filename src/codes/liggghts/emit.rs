//! Writing a LIGGGHTS run directory: the packing as a data file, the input script `in.moduli`
//! that runs the reference state and the four signed tests in one loop, and a README.
//!
//! Everything written is a function of the packing and the spec only (no paths, no clock), so
//! the same inputs give the same bytes.

use super::law::{dampers, law_doc, model, stiffness};
use super::{Case, CASES, DATA, INPUT, LOG};
use crate::io::Packing;
use crate::material::Material;
use crate::physics::{ContactLaw, WithLaw};
use crate::spec::TestSpec;
use crate::system::{Contacts, System};
use anyhow::{bail, Context};
use std::fmt::Write as _;
use std::path::Path;

/// Fractions of critical damping of the viscous normal and tangential contact dampers, at the
/// mean contact of the reference state. Viscous damping vanishes at rest, so it does not change
/// the static state. The dampers are explicit; a grain's spin feels the tangential dampers of
/// all its contacts against only 2/5 of its mass, which bounds the tangential ratio. Measured on
/// a jammed packing at 0.93 MPa (N = 500, dt half the stable limit), steps to relax uniaxial +e:
/// frictional, both ratios equal: 0.1: 3600, 0.2: 1900, 0.3: 1400, 0.4: 155,500, 0.5: never;
/// normal 0.5 / 1.0 with tangential 0.2: 1200 / 700. Frictionless, normal ratio 0.2: 86,000,
/// 0.5: 32,000, 1.0: 18,200, 1.5: 12,100, 2.0: blew up. Each choice keeps a factor 2 below the
/// first unstable value.
pub(crate) const DAMPING_RATIOS: [f64; 2] = [1.0, 0.2];

/// The commands every input starts with: granular atoms, periodic, SI, `hard_particles` (for
/// E = 69.6 GPa), velocities communicated (the tangential history needs them).
pub(crate) const PREAMBLE: &str = "\
atom_style      granular
atom_modify     map array
boundary        p p p
newton          off
communicate     single vel yes
units           si
hard_particles  yes
";

/// Relaxation steps between two checks of the force-imbalance ratio.
pub(crate) const CHECK_EVERY: u64 = 100;

/// What the input needs to know of the reference contacts (normal Hertz law, zero tangential
/// force, as the codes see the packing before any test).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReferenceStats {
    /// Touching pairs.
    pub contacts: usize,
    /// Mean |contact force|, N: the denominator of the script's stopping rule.
    pub mean_force: f64,
    /// Mean R* delta over contacts, m^2.
    pub mean_rdelta: f64,
    /// Mean m_i m_j / (m_i + m_j) over contacts, kg.
    pub mean_meff: f64,
    /// Mean grain radius, m.
    pub mean_radius: f64,
}

/// The reference contacts of a packing under the spec's normal law, from the crossdem engine's
/// own pair loop.
pub(crate) fn reference_stats(p: &Packing, spec: &TestSpec) -> ReferenceStats {
    let m = &spec.material;
    spec.law.with_normal(
        m,
        Stats {
            p,
            m,
            skin: spec.skin,
        },
    )
}

struct Stats<'a> {
    p: &'a Packing,
    m: &'a Material,
    skin: f64,
}

impl WithLaw for Stats<'_> {
    type Out = ReferenceStats;
    fn run<L: ContactLaw + Copy + 'static>(self, law: L) -> ReferenceStats {
        let p = self.p;
        let mut sys = System::from_packing(p, self.m, self.skin);
        let mut c = Contacts::new(law);
        sys.compute_forces(&mut c, 0.0, false);
        let (mut n, mut f, mut rd, mut me) = (0usize, 0.0, 0.0, 0.0);
        for t in sys.touching(&c) {
            let (i, j) = (t.i, t.j);
            n += 1;
            f += c.pair_force(t.k).norm();
            rd += t.r_star * t.delta;
            me += sys.mass[i] * sys.mass[j] / (sys.mass[i] + sys.mass[j]);
        }
        let nf = n.max(1) as f64;
        ReferenceStats {
            contacts: n,
            mean_force: f / nf,
            mean_rdelta: rd / nf,
            mean_meff: me / nf,
            mean_radius: p.radius.iter().sum::<f64>() / p.len() as f64,
        }
    }
}

/// True when the law has tangential forces (and torques) to balance.
pub(crate) fn frictional(spec: &TestSpec) -> bool {
    spec.alpha > 0.0 && spec.friction > 0.0
}

/// Write `in.moduli`, `packing.data` and `README.md` into `dir`.
pub(crate) fn write_run_dir(
    p: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
    dir: &Path,
) -> anyhow::Result<()> {
    write_cases(p, packing_path, spec, dir, &CASES)
}

/// [`write_run_dir`] with only some of the passes (the benchmark's single uniaxial +e test).
pub(crate) fn write_cases(
    p: &Packing,
    packing_path: &Path,
    spec: &TestSpec,
    dir: &Path,
    cases: &[Case],
) -> anyhow::Result<()> {
    if !p.cell.is_orthorhombic() {
        bail!(
            "LIGGGHTS-PUBLIC 3.8 cannot run this packing: its cell is triclinic, and this build \
             silently loses periodic contacts in triclinic cells; give an orthorhombic cell (\"L\")"
        );
    }
    spec.material.validate().map_err(anyhow::Error::msg)?;
    let stats = reference_stats(p, spec);
    if stats.contacts == 0 {
        bail!("the packing has no contacts: there is nothing to test");
    }
    let name = packing_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "packing".into());
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let write = |file: &str, text: String| {
        let path = dir.join(file);
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))
    };
    write(DATA, data_file(p, &name, spec.material.density))?;
    write(INPUT, input_script(p, &name, spec, &stats, cases))?;
    write("README.md", readme(p, &name, spec))?;
    Ok(())
}

/// A number as LIGGGHTS reads it back bit for bit: Rust's shortest round-trip form.
pub(crate) fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || (1e-3..1e7).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A coordinate wrapped into [0, l), unchanged when it already is.
fn wrap(x: f64, l: f64) -> f64 {
    if (0.0..l).contains(&x) {
        return x;
    }
    let w = x - (x / l).floor() * l;
    if (0.0..l).contains(&w) {
        w
    } else {
        0.0
    }
}

/// The packing as a `read_data` file for `atom_style granular`:
/// `id type diameter density x y z`, one atom type, the cell's corner at the origin.
pub(crate) fn data_file(p: &Packing, name: &str, density: f64) -> String {
    let h = p.cell.matrix();
    let l = [h[(0, 0)], h[(1, 1)], h[(2, 2)]];
    let mut s = String::with_capacity(80 * p.len() + 256);
    let _ = writeln!(s, "LIGGGHTS data file of {name} written by crossdem\n");
    let _ = writeln!(s, "{} atoms", p.len());
    let _ = writeln!(s, "1 atom types\n");
    for (k, ax) in ["x", "y", "z"].iter().enumerate() {
        let _ = writeln!(s, "0 {} {ax}lo {ax}hi", num(l[k]));
    }
    let _ = writeln!(s, "\nAtoms\n");
    crate::codes::atom_lines(&mut s, p, density, num, |x| {
        [wrap(x.x, l[0]), wrap(x.y, l[1]), wrap(x.z, l[2])]
    });
    s
}

/// The 13 columns of `compute pair/gran/local pos id force delta`, always in this order:
/// x_i (3), x_j (3, owner position of the partner, wrapped), id_i, id_j, periodic flag, force on
/// i (3), overlap.
const CONTACT_COLUMNS: usize = 13;

fn contact_dump(id: &str, file: &str) -> String {
    let cols: Vec<String> = (1..=CONTACT_COLUMNS)
        .map(|k| format!("c_contacts[{k}]"))
        .collect();
    let fmt = vec!["%.17g"; CONTACT_COLUMNS].join(" ");
    format!(
        "dump            {id} all local 1 {file} {}\ndump_modify     {id} format \"{fmt}\"\n",
        cols.join(" ")
    )
}

/// The input's header comment: the law, the protocol and the output, with this packing's numbers.
fn script_header(p: &Packing, name: &str, spec: &TestSpec, st: &ReferenceStats) -> String {
    format!(
        r#"# crossdem moduli tests of {name} ({n} grains, orthorhombic periodic cell) for
# LIGGGHTS-PUBLIC 3.8 (pair_style gran). Run: liggghts -in {INPUT} -log {LOG}
# (or mpirun --allow-run-as-root -np N liggghts -in {INPUT} -log {LOG}); see README.md.
#
{law}
#   time step dt = {dt:.6e} s = half the stable limit dt_crit = {dtc:.6e} s of the stiffest
#     reference contact (normal, tangential and rolling modes); neighbour skin {skin:.6e} m.
#
# Protocol (the same as crossdem moduli): the reference state is the packing exactly as given,
# at rest, tangential springs at zero force. Strain amplitude e = {e:e} (tensor strain,
# compression positive). Each test (uniaxial eps = diag(e,0,0), biaxial eps = diag(-e,e,0))
# and each sign s restarts from the data file (clear + read_data), maps the cell by
# F = I - s eps over {na} steps with affine velocities (fix deform ... erate ... remap v, fix
# nve/noforce: no forces integrated, no spin) so that the tangential springs are loaded, then
# stops the grains and evaluates the forces once (run 0, no history update: the affine state),
# then relaxes at fixed cell with fix nve/sphere and the contact dampers until the
# force-imbalance ratio (mean |net force| / mean |contact force|, torques folded in with a
# frictional law) is below tol = {tol:e}, checked every {chk} steps, or {maxs} steps have run.
# The relaxed state is recorded as it stands (set cannot zero spins in 3.8; the dampers' part
# of the forces is of the order of the residual). LIGGGHTS 3.8 has no FIRE (min_style cg only,
# with a line search on an energy pair gran does not compute). Pure shear (xy) is not run:
# triclinic cells lose periodic contacts in this build.
#
# Output per pass (crossdem reads these): NAME.affine.contacts, NAME.relaxed.contacts
# (compute pair/gran/local pos id force delta, %.17g), NAME.relaxed.grains (net force and torque
# per grain), NAME.status (relaxation steps, imbalance, lx ly lz), reference.contacts; the log
# marks each pass with "crossdem case NAME begin/end".

"#,
        chk = CHECK_EVERY,
        dt = spec.dt,
        dtc = spec.dt_crit,
        e = spec.strain,
        law = law_doc(spec, st),
        maxs = spec.max_steps,
        n = p.len(),
        na = spec.affine_steps,
        skin = spec.skin,
        tol = spec.tol,
    )
}

/// The input's variables (material, law, damping, protocol), the list of passes and the set-up of
/// each pass up to the stopping rule's inputs.
fn script_settings(spec: &TestSpec, st: &ReferenceStats, cases: &[Case]) -> String {
    let m = &spec.material;
    let mu = if spec.alpha > 0.0 { spec.friction } else { 0.0 };
    let names: Vec<&str> = cases.iter().map(|c| c.name).collect();
    let comp = |k: usize| -> String {
        cases
            .iter()
            .map(|c: &Case| num(c.strain[k]))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let affine: Vec<&str> = cases
        .iter()
        .map(|c| if c.test.is_some() { "1" } else { "0" })
        .collect();
    format!(
        r#"# ---- material and law (SI)
variable        G equal {g}
variable        nu equal {nu}
variable        alpha equal {alpha}
variable        mu equal {mu}
{stiffness}
# ---- contact damping (viscous: zero at rest)
variable        zeta_n equal {zn}
variable        zeta_t equal {zt}
variable        meff_ref equal {me_s}
variable        rdelta_ref equal {rd_s}
{dampers}
# ---- protocol
variable        e equal {e_s}
variable        n_affine equal {na}
variable        dt equal {dt_s}
variable        skin equal {skin_s}
variable        tol equal {tol_s}
variable        max_steps equal {maxs}
variable        check_every equal {chk}
# mean |contact force| (N) and mean radius (m) of the reference state, for the stopping rule
variable        fc_ref equal {fc_s}
variable        r_mean equal {rm_s}

# ---- the passes: name, diagonal of s eps / e (xx, yy), affine step or not
variable        case index {names}
variable        sx index {sx}
variable        sy index {sy}
variable        affine index {aff}

label           case
clear
print           "crossdem case ${{case}} begin"
{preamble}read_data       {DATA}
neighbor        ${{skin}} bin
neigh_modify    delay 0

fix             kn all property/global kn peratomtypepair 1 ${{kn}}
fix             kt all property/global kt peratomtypepair 1 ${{kt}}
fix             gamman all property/global gamman peratomtypepair 1 ${{gamman}}
fix             gammat all property/global gammat peratomtypepair 1 ${{gammat}}
fix             cof all property/global coefficientFriction peratomtypepair 1 ${{mu}}
pair_style      gran model {model} tangential history
pair_coeff      * *
timestep        ${{dt}}

compute         contacts all pair/gran/local pos id force delta
compute         torque all property/atom tqx tqy tqz
variable        fnet atom sqrt(fx*fx+fy*fy+fz*fz)
variable        tnet atom sqrt(c_torque[1]^2+c_torque[2]^2+c_torque[3]^2)
compute         fnet all reduce sum v_fnet
compute         tnet all reduce sum v_tnet
variable        fimb equal c_fnet/(atoms*${{fc_ref}})
variable        timb equal c_tnet/(atoms*${{fc_ref}}*${{r_mean}})
"#,
        aff = affine.join(" "),
        alpha = num(spec.alpha),
        dampers = dampers(spec),
        model = model(spec),
        stiffness = stiffness(spec),
        chk = CHECK_EVERY,
        dt_s = num(spec.dt),
        e_s = num(spec.strain),
        fc_s = num(st.mean_force),
        g = num(m.shear_modulus),
        maxs = spec.max_steps,
        me_s = num(st.mean_meff),
        mu = num(mu),
        na = spec.affine_steps,
        names = names.join(" "),
        nu = num(m.poisson),
        preamble = PREAMBLE,
        rd_s = num(st.mean_rdelta),
        rm_s = num(st.mean_radius),
        skin_s = num(spec.skin),
        sx = comp(0),
        sy = comp(1),
        tol_s = num(spec.tol),
        zn = num(DAMPING_RATIOS[0]),
        zt = num(DAMPING_RATIOS[1]),
    )
}

/// The input's passes: the affine step, the relaxation at fixed cell and the reference state.
fn script_passes() -> String {
    format!(
        r#"variable        steps equal step
variable        Lx equal lx
variable        Ly equal ly
variable        Lz equal lz
thermo_style    custom step v_imbalance
thermo          ${{check_every}}

if              "${{affine}} == 0" then "jump SELF reference"

# ---- affine step: F = I - s eps at constant rate, grains moving with the affine velocity field
variable        rx equal -(${{sx}})*${{e}}/(${{n_affine}}*${{dt}})
variable        ry equal -(${{sy}})*${{e}}/(${{n_affine}}*${{dt}})
variable        xc equal 0.5*(xlo+xhi)
variable        yc equal 0.5*(ylo+yhi)
variable        vx atom ${{rx}}*(x-${{xc}})
variable        vy atom ${{ry}}*(y-${{yc}})
velocity        all set v_vx v_vy 0.0 units box
fix             affine all deform 1 x erate ${{rx}} y erate ${{ry}} remap v
fix             drift all nve/noforce
run             ${{n_affine}}
unfix           drift
unfix           affine
velocity        all set 0.0 0.0 0.0 units box
reset_timestep  0
# the integrator is defined before this run 0, which initialises it: the relaxation's
# `run ... pre no` chunks skip the set-up and would not pick up a fix defined after it
fix             integrate all nve/sphere
{affine_dump}run             0
undump          affine

# ---- relaxation at fixed cell
label           relax
if              "${{imbalance}} < ${{tol}}" then "jump SELF relaxed"
if              "${{steps}} >= ${{max_steps}}" then "jump SELF relaxed"
run             ${{check_every}} pre no post no
jump            SELF relax
label           relaxed
print           "${{steps}} ${{imbalance}} ${{Lx}} ${{Ly}} ${{Lz}}" file ${{case}}.status
{relaxed_dump}dump            grains all custom 1 ${{case}}.relaxed.grains id fx fy fz tqx tqy tqz
dump_modify     grains format "%d %.17g %.17g %.17g %.17g %.17g %.17g" sort id
run             0
jump            SELF next

# ---- the reference state
label           reference
{reference_dump}run             0
print           "0 ${{imbalance}} ${{Lx}} ${{Ly}} ${{Lz}}" file reference.status

label           next
print           "crossdem case ${{case}} end"
next            case sx sy affine
jump            SELF case
print           "crossdem all cases done"
"#,
        affine_dump = contact_dump("affine", "${case}.affine.contacts"),
        relaxed_dump = contact_dump("relaxed", "${case}.relaxed.contacts"),
        reference_dump = contact_dump("reference", "reference.contacts"),
    )
}

fn input_script(
    p: &Packing,
    name: &str,
    spec: &TestSpec,
    st: &ReferenceStats,
    cases: &[Case],
) -> String {
    let mut s = script_header(p, name, spec, st);
    s += &script_settings(spec, st, cases);
    let w = &mut s;
    if frictional(spec) {
        let _ = writeln!(
            w,
            "variable        imbalance equal 0.5*(v_fimb+v_timb+abs(v_fimb-v_timb))"
        );
    } else {
        let _ = writeln!(w, "variable        imbalance equal v_fimb");
    }
    s += &script_passes();
    s
}

fn readme(p: &Packing, name: &str, spec: &TestSpec) -> String {
    format!(
        r#"# LIGGGHTS run directory: moduli tests of {name}

Written by `crossdem emit --code liggghts` for {n} grains, alpha = {alpha}, friction = {mu},
strain e = {e:e}. Everything needed is here: `{DATA}` (the packing, `atom_style granular`:
id type diameter density x y z, SI units) and `{INPUT}` (the law, the protocol and the meaning
of every parameter are in its header).

Run it by hand with LIGGGHTS-PUBLIC 3.8 (Debian package `liggghts`):

    liggghts -in {INPUT} -log {LOG}
    mpirun --allow-run-as-root -np 2 liggghts -in {INPUT} -log {LOG}

`-in` is required (the script loops with `jump SELF`, which cannot read from stdin). The script
runs five passes: `reference`, `uniaxial_plus`, `uniaxial_minus`, `biaxial_plus`,
`biaxial_minus`; each restarts from the data file. It writes, per pass, `NAME.affine.contacts`
and `NAME.relaxed.contacts` (one row per contact: x_i, x_j (wrapped: apply the minimum image),
id_i, id_j, periodic flag, force on i, overlap), `NAME.relaxed.grains` (net force and torque per
grain) and `NAME.status` (relaxation steps, imbalance, cell lengths); `reference.contacts` holds
the reference state.

`crossdem run --code liggghts --packing {name} ...` emits this directory, runs it and reads
these files into a crossdem.moduli.v1 result (`result.json`): the symmetric Love-Weber stress is
summed from the contact rows, the moduli come from central differences of the two signs.
Pure shear is not run: LIGGGHTS-PUBLIC 3.8 loses periodic contacts in triclinic cells.
"#,
        n = p.len(),
        alpha = num(spec.alpha),
        mu = num(spec.friction),
        e = spec.strain,
    )
}
