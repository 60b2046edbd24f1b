//! The exact solver with a chosen method and ordering, timed:
//! `cargo run --release --example exact_solve -- P.csv ALPHA [auto|cholesky|pcg] [auto|amd|nd]`.
//!
//! With the paper's glass, Hertz (ALPHA 0) or Hertz-Mindlin (ALPHA > 0, friction 0.3) at the
//! packing's forces, prints the unknowns, the factor's entries, the solve's time and residual and
//! the relaxed K and G; `crossdem moduli --relax exact` uses `auto` for both (then K and G are printed too). Run it under
//! `/usr/bin/time -f %M` for the peak memory.

use crossdem::io::{Packing, PackingFile};
use crossdem::linear::{self, assemble, order, solve};
use crossdem::material::Material;
use crossdem::physics::{ContactLaw, Hertz, HertzMindlin};
use crossdem::system::{Contacts, System};
use std::time::Instant;

fn run<L: ContactLaw>(p: &Packing, law: L, method: &str, ordering: &str) {
    let m = Material::default();
    let t0 = Instant::now();
    let mut sys = System::from_packing(p, &m, 0.1 * p.max_radius());
    let mut c = Contacts::new(law);
    sys.compute_forces(&mut c, 0.0, false);
    if method == "auto" && ordering == "auto" {
        let st = linear::stiffness(&sys, &c).expect("solves");
        println!(
            "n {} unknowns {} {:?} factor_entries {} iterations {} residual {:.2e} \
             K {:.12e} G {:.12e} stiffness_s {:.2} (set-up {:.2} s)",
            p.len(),
            st.unknowns,
            st.method,
            st.factor_entries,
            st.refinements,
            st.residual,
            linear::bulk(&st.relaxed),
            linear::shear(&st.relaxed),
            st.wall_s,
            t0.elapsed().as_secs_f64() - st.wall_s
        );
        return;
    }
    let cs = assemble::contacts(&sys, &c);
    let dofs = assemble::number_dofs(sys.len(), &cs, L::FRICTIONAL);
    let layout = order::layout(&sys.cell, &sys.pos);
    let method = match method {
        "cholesky" => solve::Method::Cholesky,
        "pcg" => solve::Method::Pcg,
        _ => solve::Method::auto(&dofs),
    };
    let ordering = match ordering {
        "amd" => solve::Ordering::Amd,
        "nd" => solve::Ordering::Dissection(&layout),
        _ => solve::Ordering::auto(&dofs, &layout),
    };
    let t1 = Instant::now();
    let sol = solve::solve_ordered(&cs, &dofs, method, ordering).expect("solves");
    println!(
        "n {} unknowns {} method {:?} ordering {:?} factor_entries {} iterations {} \
         solve_s {:.2} residual {:.2e} (set-up {:.2} s)",
        p.len(),
        dofs.len,
        sol.method,
        match ordering {
            solve::Ordering::Amd => "amd",
            solve::Ordering::Dissection(_) => "nd",
        },
        sol.factor_entries,
        sol.refinements,
        t1.elapsed().as_secs_f64(),
        sol.residual,
        (t1 - t0).as_secs_f64(),
    );
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let p = Packing::read(std::path::Path::new(&a[1])).expect("reads the packing");
    let alpha: f64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let method = a.get(3).map(String::as_str).unwrap_or("auto");
    let ordering = a.get(4).map(String::as_str).unwrap_or("auto");
    let m = Material::default();
    crossdem::parallel::in_pool(|| {
        if alpha == 0.0 {
            run(&p, Hertz::from_material(&m), method, ordering);
        } else {
            run(
                &p,
                HertzMindlin::from_material(&m, alpha, 0.3),
                method,
                ordering,
            );
        }
    });
}
