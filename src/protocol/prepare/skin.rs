//! The neighbour list's skin during the minimisation stage, chosen from the rate of rebuilds.
//!
//! A list holds while no grain has moved half the skin since it was built, so its rebuilds come
//! as often as the fastest grain covers that: every 8 steps or so while the gas jams (grains
//! still fast, rattlers crossing their cages) and almost never at the target. A rebuild costs
//! several steps, a wider skin a few more pairs in every step: over `WINDOW` steps the skin
//! doubles (up to `MAX_GROWTH` times the stage's own) while a rebuild comes more often than every
//! `MIN_INTERVAL` steps, and halves back towards the stage's own after a window without one. The
//! rule reads step and build counts only, so the bits do not depend on the thread count or the
//! machine; the skin changes only which pairs the list holds, never a force.

use crate::system::System;

/// Steps between two looks at the rebuild rate.
const WINDOW: u64 = 200;

/// Fewer steps than this per rebuild over a window doubles the skin.
const MIN_INTERVAL: u64 = 15;

/// The widest skin, as a multiple of the stage's own.
const MAX_GROWTH: f64 = 4.0;

/// The skin rule's state: the stage's own skin, the counts at the start of the window and the
/// widest skin so far (a multiple of the stage's own).
#[derive(Debug, Clone, Copy)]
pub(super) struct SkinControl {
    base: f64,
    window_steps: u64,
    window_builds: u64,
    widest: f64,
}

impl SkinControl {
    /// The rule for `sys`, whose present skin is the stage's own, at step `steps`.
    pub(super) fn new(sys: &System, steps: u64) -> Self {
        SkinControl {
            base: sys.nl.skin,
            window_steps: steps,
            window_builds: sys.nl.builds,
            widest: 1.0,
        }
    }

    /// The widest skin the rule has used, as a multiple of the stage's own.
    pub(super) fn widest(&self) -> f64 {
        self.widest
    }

    /// At step `steps`: at the end of a window, widen or narrow the skin by the window's rebuild
    /// rate; returns the new skin as a multiple of the stage's own, and why, where it changed.
    pub(super) fn update(&mut self, sys: &mut System, steps: u64) -> Option<(f64, String)> {
        if steps < self.window_steps + WINDOW {
            return None;
        }
        let builds = sys.nl.builds - self.window_builds;
        let span = steps - self.window_steps;
        self.window_steps = steps;
        let skin = sys.nl.skin;
        let wider = (2.0 * skin).min(MAX_GROWTH * self.base);
        let narrower = (0.5 * skin).max(self.base);
        let change = if builds * MIN_INTERVAL > span && wider > skin {
            Some((
                wider,
                format!("a rebuild every fewer than {MIN_INTERVAL} steps"),
            ))
        } else if builds == 0 && narrower < skin {
            Some((narrower, format!("no rebuild in {span} steps")))
        } else {
            None
        };
        if let Some((new, _)) = &change {
            sys.nl.set_skin(*new);
        }
        self.window_builds = sys.nl.builds;
        let change = change.map(|(new, why)| (new / self.base, why));
        if let Some((growth, _)) = &change {
            self.widest = self.widest.max(*growth);
        }
        change
    }

    /// Back to the stage's own skin (the list rebuilds at the next force evaluation if it differs).
    pub(super) fn restore(&self, sys: &mut System) {
        if sys.nl.skin != self.base {
            sys.nl.set_skin(self.base);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::fcc;
    use crate::material::Material;

    #[test]
    fn the_skin_widens_while_rebuilds_are_frequent_and_narrows_back_without_them() {
        let p = fcc(2, 1e-4, 1e-4);
        let mut sys = System::from_packing(&p, &Material::default(), 1e-5);
        let mut rule = SkinControl::new(&sys, 0);
        // within a window nothing changes
        assert_eq!(rule.update(&mut sys, 100), None);
        // 20 builds in 200 steps (one per 10): wider, twice, then capped at four times
        sys.nl.builds += 20;
        assert_eq!(rule.update(&mut sys, 200).map(|c| c.0), Some(2.0));
        assert!(sys.nl.needs_rebuild(&sys.pos, &sys.cell));
        sys.nl.builds += 20;
        assert_eq!(rule.update(&mut sys, 400).map(|c| c.0), Some(4.0));
        sys.nl.builds += 20;
        assert_eq!(rule.update(&mut sys, 600), None);
        // one build per 20 steps: kept; none: halved, then back to the stage's own
        sys.nl.builds += 10;
        assert_eq!(rule.update(&mut sys, 800), None);
        assert_eq!(rule.update(&mut sys, 1000).map(|c| c.0), Some(2.0));
        assert_eq!(rule.update(&mut sys, 1200).map(|c| c.0), Some(1.0));
        assert_eq!(rule.update(&mut sys, 1400), None);
        assert_eq!(sys.nl.skin, 1e-5);
        assert_eq!(rule.widest(), 4.0);
    }
}
