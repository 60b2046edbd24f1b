//! A user's laboratory data (`[study] experiment = "FILE.csv"`): columns `p` and any of `K, mu,
//! v_p, v_s` (SI: Pa, m/s; an empty cell is a value not measured), overlaid on Figures 1a, 1b and
//! the sound-speed figure, and the distance of the simulation from the data per quantity.
//!
//! The distance: at each measured pressure inside the simulated range the simulated value is
//! interpolated linearly in (log p, log value) between the two neighbouring pressures (moduli and
//! speeds are power laws of p to a good approximation), and the ratio simulated / measured taken;
//! the report gives their geometric mean and the rms of their log10. Data outside the simulated
//! range are counted, not compared.

use crate::io::InputError;
use std::path::{Path, PathBuf};

/// A measured quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lab {
    /// Bulk modulus, Pa.
    K,
    /// Shear modulus, Pa.
    Mu,
    /// Compressional sound speed, m/s.
    Vp,
    /// Shear sound speed, m/s.
    Vs,
}

impl Lab {
    /// Every quantity, in the columns' order.
    pub const ALL: [Lab; 4] = [Lab::K, Lab::Mu, Lab::Vp, Lab::Vs];

    /// Its column name.
    pub fn column(self) -> &'static str {
        match self {
            Lab::K => "K",
            Lab::Mu => "mu",
            Lab::Vp => "v_p",
            Lab::Vs => "v_s",
        }
    }
}

/// The data of an experiment file.
#[derive(Debug, Clone, PartialEq)]
pub struct Experiment {
    /// The file.
    pub file: PathBuf,
    /// Per row, the pressure, Pa.
    pub p: Vec<f64>,
    /// The quantities given, each with its value per row (NaN where the cell is empty).
    pub columns: Vec<(Lab, Vec<f64>)>,
}

impl Experiment {
    /// The measured (p, value) points of `q` (none where the file has no such column).
    pub fn points(&self, q: Lab) -> Vec<(f64, f64)> {
        self.columns
            .iter()
            .filter(|(c, _)| *c == q)
            .flat_map(|(_, v)| self.p.iter().copied().zip(v.iter().copied()))
            .filter(|(_, v)| v.is_finite())
            .collect()
    }
}

/// Read an experiment file; a bad one is an error naming its file, line and column.
pub fn read_experiment(path: &Path) -> Result<Experiment, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| InputError::file(path, "empty: want a header `p,K,mu,v_p,v_s`"))?;
    let mut cols: Vec<Option<Lab>> = Vec::new();
    for name in header.split(',').map(str::trim) {
        let q = Lab::ALL.iter().find(|q| q.column() == name).copied();
        if q.is_none() && name != "p" {
            let msg = "unknown column: want p and any of K, mu, v_p, v_s (SI units)";
            return Err(InputError::at(path, hl + 1, name, msg));
        }
        if cols.contains(&q) {
            return Err(InputError::at(path, hl + 1, name, "column given twice"));
        }
        cols.push(q);
    }
    let pcol = cols
        .iter()
        .position(|c| c.is_none())
        .ok_or_else(|| InputError::at(path, hl + 1, "p", "no pressure column `p` (Pa)"))?;
    if cols.len() < 2 {
        let msg = "no quantity: want any of K, mu, v_p, v_s beside p";
        return Err(InputError::at(path, hl + 1, "p", msg));
    }
    let mut p = Vec::new();
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); cols.len()];
    for (k, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        if cells.len() != cols.len() {
            let msg = format!("{} cells, the header has {}", cells.len(), cols.len());
            return Err(InputError::at(
                path,
                k + 1,
                header_name(&cols, cells.len().min(cols.len()).saturating_sub(1)),
                msg,
            ));
        }
        for (j, cell) in cells.iter().enumerate() {
            let name = header_name(&cols, j);
            let v = if cell.is_empty() && j != pcol {
                f64::NAN
            } else {
                match cell.parse::<f64>() {
                    Ok(v) if v.is_finite() && v > 0.0 => v,
                    _ => {
                        let msg = format!("`{cell}` is not a positive number (SI units)");
                        return Err(InputError::at(path, k + 1, name, msg));
                    }
                }
            };
            if j == pcol {
                p.push(v);
            }
            values[j].push(v);
        }
    }
    if p.is_empty() {
        return Err(InputError::file(path, "no data rows"));
    }
    let columns = cols
        .iter()
        .zip(values)
        .filter_map(|(c, v)| c.map(|q| (q, v)))
        .collect();
    Ok(Experiment {
        file: path.to_path_buf(),
        p,
        columns,
    })
}

fn header_name(cols: &[Option<Lab>], j: usize) -> &'static str {
    cols.get(j).copied().flatten().map_or("p", Lab::column)
}

/// How far a simulated curve lies from measured points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Distance {
    /// The geometric mean of simulated / measured.
    pub ratio: f64,
    /// The rms of log10(simulated / measured).
    pub rms_log10: f64,
    /// Points compared (inside the simulated pressures).
    pub compared: usize,
    /// Points outside the simulated pressures, not compared.
    pub outside: usize,
}

/// `sim` interpolated at pressure `p`, linearly in (log p, log value); None outside its range.
pub fn interpolate(sim: &[(f64, f64)], p: f64) -> Option<f64> {
    let mut s: Vec<(f64, f64)> = sim
        .iter()
        .copied()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && y.is_finite())
        .collect();
    s.sort_by(|a, b| a.0.total_cmp(&b.0));
    let tol = 1e-9;
    for w in s.windows(2) {
        let (a, b) = (w[0], w[1]);
        if p >= a.0 * (1.0 - tol) && p <= b.0 * (1.0 + tol) {
            let t = ((p / a.0).ln() / (b.0 / a.0).ln()).clamp(0.0, 1.0);
            return Some((a.1.ln() + t * (b.1 / a.1).ln()).exp());
        }
    }
    s.iter()
        .find(|(x, _)| (p / x - 1.0).abs() <= tol)
        .map(|(_, y)| *y)
}

/// The distance of the simulated curve `sim` (p, value) from the measured points `lab`; None
/// where no measured point lies inside the simulated pressures.
pub fn distance(sim: &[(f64, f64)], lab: &[(f64, f64)]) -> Option<Distance> {
    let logs: Vec<f64> = lab
        .iter()
        .filter_map(|(p, v)| interpolate(sim, *p).map(|s| (s / v).log10()))
        .collect();
    if logs.is_empty() {
        return None;
    }
    let n = logs.len() as f64;
    Some(Distance {
        ratio: 10f64.powf(logs.iter().sum::<f64>() / n),
        rms_log10: (logs.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        compared: logs.len(),
        outside: lab.len() - logs.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_power_law_is_interpolated_exactly_in_log_p() {
        // v = p^(1/4): linear in (log p, log v)
        let sim: Vec<(f64, f64)> = [1e5, 1e6, 1e7]
            .iter()
            .map(|p: &f64| (*p, p.powf(0.25)))
            .collect();
        let v = interpolate(&sim, 3e5).unwrap();
        assert!((v / 3e5f64.powf(0.25) - 1.0).abs() < 1e-12);
        assert_eq!(interpolate(&sim, 2e7), None);
        // data 10 % above the curve at two pressures, one outside
        let lab = vec![
            (2e5, 1.1 * 2e5f64.powf(0.25)),
            (5e6, 1.1 * 5e6f64.powf(0.25)),
            (1e8, 1.0),
        ];
        let d = distance(&sim, &lab).unwrap();
        assert!((d.ratio - 1.0 / 1.1).abs() < 1e-12);
        assert_eq!((d.compared, d.outside), (2, 1));
    }
}
