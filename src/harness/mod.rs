//! The harness: orchestration above the engine's protocols and the reference codes. The paper's
//! study, the side-by-side benchmark, speed against error and the hard-case suite each compose
//! `protocol` (crossdem's own runs), `codes` (LAMMPS, LIGGGHTS, YADE) and the comparison.

pub mod bench;
pub mod bench_prepare;
pub mod paper;
pub mod paper_2d;
pub mod paper_ensemble;
pub mod paper_experiment;
pub mod paper_figures;
pub mod paper_report;
pub mod paper_verdicts;
pub mod scene;
pub mod speed;
pub mod speed_plot;
pub mod step_split;
pub mod strain_sweep;
pub mod stress_test;
pub mod validate;
