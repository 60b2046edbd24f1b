//! Where the memory of the frictional step goes: `cargo run --release --example mem_phases --
//! P.csv [STEPS]`.
//!
//! Runs the bench's frictional stage by hand (read the packing, the bench scene with its
//! velocities, `System::from_packing`, the first force evaluation, STEPS steps, one rebuild
//! that carries the history) and prints, per phase, the peak of live heap bytes (a counting
//! global allocator) and the process's VmHWM (reset before each phase with `clear_refs` 5),
//! each in bytes per grain, and the live heap and RSS after it.

use crossdem::dynamics::verlet::{verlet_step, Damping};
use crossdem::harness::bench::{peak_rss_bytes, reset_peak_rss, scene_for};
use crossdem::io::{Packing, PackingFile};
use crossdem::material::Material;
use crossdem::physics::HertzMindlin;
use crossdem::system::{Contacts, System};
use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};

/// The system allocator, counting live bytes and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(n: usize) {
    let now = LIVE.fetch_add(n, Relaxed) + n;
    PEAK.fetch_max(now, Relaxed);
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        grew(l.size());
        Heap.alloc(l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        LIVE.fetch_sub(l.size(), Relaxed);
        Heap.dealloc(p, l)
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        // old and new blocks coexist while the contents move
        grew(new);
        let q = Heap.realloc(p, l, new);
        LIVE.fetch_sub(l.size(), Relaxed);
        q
    }
}

#[global_allocator]
static A: Counting = Counting;

fn rss() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        .unwrap_or(0)
        * 1024
}

/// Runs `f` as one phase and prints its peaks per grain.
fn phase<T>(name: &str, n: &mut usize, f: impl FnOnce() -> T) -> T {
    reset_peak_rss();
    PEAK.store(LIVE.load(Relaxed), Relaxed);
    let out = f();
    let per = |b: u64| b as f64 / (*n).max(1) as f64;
    println!(
        "{name:<28} heap peak {:7.1} B/grain  VmHWM {:7.1} B/grain  | after: heap {:7.1}  RSS {:7.1}",
        per(PEAK.load(Relaxed) as u64),
        per(peak_rss_bytes()),
        per(LIVE.load(Relaxed) as u64),
        per(rss()),
    );
    out
}

fn main() {
    if std::env::var_os("KEEP_MALLOC_DEFAULTS").is_none() {
        crossdem::memory::return_freed_blocks();
    }
    crossdem::parallel::in_pool(run);
}

fn run() {
    let a: Vec<String> = std::env::args().collect();
    let path = a.get(1).expect("usage: mem_phases P.csv [STEPS]");
    let steps: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(100);
    // the grain count is only known after reading: count the file's lines first
    let mut n = std::fs::read_to_string(path)
        .map(|t| t.lines().count().saturating_sub(1))
        .unwrap_or(1);
    println!("N = {n}, {} threads", rayon::current_num_threads());
    phase("start", &mut n, || ());
    let p = phase("read packing", &mut n, || {
        Packing::read(std::path::Path::new(path)).expect("reads the packing")
    });
    let m = Material::default();
    let scene = phase("bench scene (velocities)", &mut n, || {
        scene_for(p, m, (1.0, 0.3), (0, steps))
    });
    let spec = scene.spec;
    let law = HertzMindlin::from_material(&spec.material, spec.alpha, spec.friction);
    let mut sys = phase("System::from_packing", &mut n, || {
        System::from_packing(&scene.packing, &spec.material, spec.skin)
    });
    sys.vel = scene.velocities();
    let mut c = Contacts::new(law);
    phase("first force evaluation", &mut n, || {
        sys.compute_forces(&mut c, spec.dt, false)
    });
    let builds = sys.nl.builds;
    phase("steps", &mut n, || {
        for _ in 0..steps {
            verlet_step(&mut sys, &mut c, spec.dt, Damping::None);
        }
    });
    println!(
        "  {} rebuilds in the steps, {:.2} list pairs per grain",
        sys.nl.builds - builds,
        sys.nl.pairs.len() as f64 / n as f64
    );
    // a rebuild with history: one grain moved past the skin and back
    phase("rebuild carrying history", &mut n, || {
        let x = sys.pos[0];
        sys.pos[0].x += spec.skin;
        sys.refresh_neighbors(&mut c);
        sys.pos[0] = x;
    });
    phase("steps after the rebuild", &mut n, || {
        for _ in 0..steps {
            verlet_step(&mut sys, &mut c, spec.dt, Damping::None);
        }
    });
}
