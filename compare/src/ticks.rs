//! Tick positions and tick labels of publication figures: at least four labelled ticks per axis,
//! log axes at decades (or 1-2-5 steps, or 1-9, where few decades are shown), linear axes at
//! 1-2-5 steps, and labels in plain decimals with the unit's SI prefix in the axis title
//! (`p (MPa)`: 0.1, 1, 10) or, where one prefix cannot cover the axis, in decades (10⁻⁹). No label
//! is ever in exponent notation (`1e5`, `1.000e9`).

/// How an axis's values are labelled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Unit {
    /// A unit that takes SI prefixes (`Pa`, `s`): the prefix goes into the axis title.
    Si(&'static str),
    /// A unit written as is (`m/s`), or `""` for a pure number.
    Plain(&'static str),
}

/// An axis's title (name and unit) and its ticks (value, label).
#[derive(Debug, Clone, PartialEq)]
pub struct Labelled {
    /// `name (unit)`, the unit with its prefix.
    pub title: String,
    /// The ticks inside the range, in increasing order, each with its label.
    pub ticks: Vec<(f64, String)>,
}

/// Fewest labelled ticks on an axis.
pub const MIN_TICKS: usize = 4;

/// Ticks of a log axis over lo..hi (lo > 0): decades (every second or third one where there are
/// more than ten), else 1-2-5 or 1..9 per decade, and linear steps over less than a decade; at
/// least [`MIN_TICKS`].
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    let (d0, d1) = ((a - 1e-9).ceil() as i32, (b + 1e-9).floor() as i32);
    let decades: Vec<i32> = (d0..=d1).collect();
    if decades.len() >= MIN_TICKS {
        let step = decades.len().div_ceil(10);
        return decades
            .iter()
            .step_by(step)
            .map(|d| 10f64.powi(*d))
            .collect();
    }
    if hi < 10.0 * lo {
        // less than a decade: evenly spaced values read better than 1..9 crowding one end
        return linear_ticks(lo, hi);
    }
    for mantissas in [
        &[1.0, 2.0, 5.0][..],
        &[1.0, 2.0, 3.0, 5.0],
        &[1., 2., 3., 4., 5., 6., 7., 8., 9.],
    ] {
        let v: Vec<f64> = ((d0 - 1)..=d1)
            .flat_map(|d| mantissas.iter().map(move |m| m * 10f64.powi(d)))
            .filter(|v| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9))
            .collect();
        if v.len() >= MIN_TICKS {
            return v;
        }
    }
    linear_ticks(lo, hi)
}

/// Ticks of a linear axis over lo..hi: the largest 1-2-5 step that gives at least
/// [`MIN_TICKS`] ticks.
pub fn linear_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).abs().max(1e-300);
    let top = span.log10().ceil() as i32;
    for e in (top - 3..=top).rev() {
        for m in [5.0, 2.0, 1.0] {
            let step = m * 10f64.powi(e);
            let k0 = (lo / step - 1e-9).ceil() as i64;
            let k1 = (hi / step + 1e-9).floor() as i64;
            if k1 - k0 + 1 >= MIN_TICKS as i64 {
                // k * step, rounded to the step's decimals so that 0.30000000000000004 is 0.3
                return (k0..=k1)
                    .map(|k| round_to(k as f64 * step, e - 2))
                    .collect();
            }
        }
    }
    vec![lo, lo + span / 3.0, lo + 2.0 * span / 3.0, hi]
}

fn round_to(v: f64, e: i32) -> f64 {
    let s = 10f64.powi(-e);
    (v * s).round() / s
}

/// The SI prefix of 10^e (e a multiple of 3, -15..=12).
fn prefix(e: i32) -> &'static str {
    match e {
        -15 => "f",
        -12 => "p",
        -9 => "n",
        -6 => "µ",
        -3 => "m",
        3 => "k",
        6 => "M",
        9 => "G",
        12 => "T",
        _ => "",
    }
}

/// `10` and `d` in superscript digits: 10⁻⁹, 10⁵.
pub fn decade(d: i32) -> String {
    let digits = d.to_string();
    let sup = digits.chars().map(|c| match c {
        '-' => '⁻',
        '0' => '⁰',
        '1' => '¹',
        '2' => '²',
        '3' => '³',
        '4' => '⁴',
        '5' => '⁵',
        '6' => '⁶',
        '7' => '⁷',
        '8' => '⁸',
        _ => '⁹',
    });
    std::iter::once("10".to_string())
        .chain(sup.map(String::from))
        .collect()
}

/// `v` in plain decimals with the fewest decimals (up to 6) that write it to 1e-9 of itself.
pub fn plain(v: f64) -> String {
    for k in 0..=6usize {
        let s = format!("{v:.k$}");
        let back: f64 = s.parse().unwrap_or(f64::NAN);
        if (back - v).abs() <= 1e-9 * v.abs().max(1e-300) {
            return if s
                .trim_start_matches('-')
                .trim_matches(['0', '.'])
                .is_empty()
            {
                "0".into()
            } else {
                s
            };
        }
    }
    format!("{v:.6}")
}

/// A value with its unit's SI prefix, in plain decimals: `si(1e5, "Pa")` is `100 kPa`.
pub fn si(v: f64, unit: &str) -> String {
    let e = if v == 0.0 || !v.is_finite() {
        0
    } else {
        (((v.abs().log10() + 1e-9).floor() as i32).div_euclid(3) * 3).clamp(-15, 12)
    };
    let m = v / 10f64.powi(e);
    let m = (m * 1e3).round() / 1e3;
    format!("{} {}{unit}", plain(m), prefix(e))
}

/// The title and labelled ticks of an axis `name` in `unit` over lo..hi.
pub fn axis(name: &str, unit: Unit, (lo, hi): (f64, f64), log: bool) -> Labelled {
    let values = if log {
        log_ticks(lo, hi)
    } else {
        linear_ticks(lo, hi)
    };
    let top = values.iter().fold(0f64, |m, v| m.max(v.abs()));
    let (base, e) = match unit {
        Unit::Si(u) if top > 0.0 => (
            u,
            (((top.log10() + 1e-9).floor() as i32).div_euclid(3) * 3).clamp(-15, 12),
        ),
        Unit::Si(u) => (u, 0),
        Unit::Plain(u) => (u, 0),
    };
    let scale = 10f64.powi(e);
    let smallest = values
        .iter()
        .filter(|v| **v != 0.0)
        .fold(f64::INFINITY, |m, v| m.min(v.abs() / scale));
    let fits = smallest >= 0.01 && top / scale < 1e5;
    let decades = log
        && values
            .iter()
            .all(|v| (v.log10() - v.log10().round()).abs() < 1e-9);
    let (unit_text, ticks) = if fits {
        let t = if log {
            values.iter().map(|v| (*v, plain(*v / scale))).collect()
        } else {
            common_decimals(&values, scale)
        };
        (format!("{}{base}", prefix(e)), t)
    } else if decades {
        let t = values
            .iter()
            .map(|v| (*v, decade(v.log10().round() as i32)))
            .collect();
        (base.to_string(), t)
    } else {
        let t = values.iter().map(|v| (*v, times_decade(*v))).collect();
        (base.to_string(), t)
    };
    let title = if unit_text.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({unit_text})")
    };
    Labelled { title, ticks }
}

/// `v` as a mantissa times a decade: 2×10⁻⁹ (10⁻⁹ where the mantissa is 1, 0 for 0).
fn times_decade(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let d = (v.abs().log10() + 1e-9).floor() as i32;
    let m = (v / 10f64.powi(d) * 1e3).round() / 1e3;
    if m == 1.0 {
        decade(d)
    } else {
        format!("{}×{}", plain(m), decade(d))
    }
}

/// Labels of linear ticks divided by `s`, all with the decimals of the finest one (0.0, 0.5, 1.0).
fn common_decimals(values: &[f64], s: f64) -> Vec<(f64, String)> {
    let k = values
        .iter()
        .map(|v| plain(v / s).split_once('.').map_or(0, |(_, f)| f.len()))
        .max()
        .unwrap_or(0);
    values
        .iter()
        .map(|v| {
            let t = format!("{:.k$}", v / s);
            let t = if t
                .trim_start_matches('-')
                .trim_matches(['0', '.'])
                .is_empty()
            {
                format!("{:.k$}", 0.0)
            } else {
                t
            };
            (*v, t)
        })
        .collect()
}

/// Whether a label is in exponent notation (`1e5`, `1.000e9`, `2E-3`).
pub fn is_exponent_notation(s: &str) -> bool {
    let b = s.as_bytes();
    (1..b.len().saturating_sub(1)).any(|i| {
        (b[i] == b'e' || b[i] == b'E')
            && b[i - 1].is_ascii_digit()
            && (b[i + 1].is_ascii_digit() || b[i + 1] == b'-' || b[i + 1] == b'+')
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn labels(l: &Labelled) -> Vec<&str> {
        l.ticks.iter().map(|t| t.1.as_str()).collect()
    }

    fn check(l: &Labelled) {
        let ls = labels(l);
        assert!(ls.len() >= MIN_TICKS, "{l:?}");
        let mut d = ls.clone();
        d.sort();
        d.dedup();
        assert_eq!(d.len(), ls.len(), "labels not distinct: {l:?}");
        assert!(!ls.iter().any(|s| is_exponent_notation(s)), "{l:?}");
    }

    #[test]
    fn pressures_from_a_tenth_to_ten_mpa_are_labelled_in_mpa() {
        let l = axis("p", Unit::Si("Pa"), (7e4, 1.4e7), true);
        assert_eq!(l.title, "p (MPa)");
        assert_eq!(labels(&l), ["0.1", "0.2", "0.5", "1", "2", "5", "10"]);
        check(&l);
    }

    #[test]
    fn moduli_up_to_a_gigapascal_and_wide_ranges_in_decades() {
        let l = axis("K", Unit::Si("Pa"), (1.5e8, 1.2e9), true);
        check(&l);
        assert_eq!(l.title, "K (GPa)");
        assert_eq!(labels(&l), ["0.2", "0.4", "0.6", "0.8", "1", "1.2"]);
        let l = axis("|relative difference|", Unit::Plain(""), (1e-16, 1.0), true);
        check(&l);
        assert_eq!(labels(&l)[0], "10⁻¹⁶");
        assert_eq!(l.title, "|relative difference|");
    }

    #[test]
    fn short_linear_axes_get_four_distinct_labels() {
        // Fig. 4b's time axis: microseconds, not 0.000
        let l = axis("time", Unit::Si("s"), (0.0, 3.2e-5), false);
        assert_eq!(l.title, "time (µs)");
        check(&l);
        assert_eq!(labels(&l)[..3], ["0", "10", "20"]);
        let l = axis("α", Unit::Plain(""), (-0.08, 1.08), false);
        assert_eq!(labels(&l), ["0.0", "0.2", "0.4", "0.6", "0.8", "1.0"]);
        let l = axis("Z", Unit::Plain(""), (5.9, 6.3), false);
        check(&l);
        // tiny pure numbers on a log axis: mantissa times decade
        let l = axis("strain", Unit::Plain(""), (1.5e-9, 9e-8), true);
        check(&l);
        assert_eq!(labels(&l)[0], "2×10⁻⁹");
        // N from 48 to 187: 60, 80, ... 180, not 50, 60, ... 100 and nothing beyond
        let l = axis("N", Unit::Plain(""), (48.0, 187.0), true);
        assert_eq!(labels(&l), ["60", "80", "100", "120", "140", "160", "180"]);
        let l = axis("v", Unit::Plain("m/s"), (250.0, 260.0), true);
        check(&l);
        assert_eq!(l.title, "v (m/s)");
    }

    #[test]
    fn values_and_exponents() {
        assert_eq!(si(1e5, "Pa"), "100 kPa");
        assert_eq!(si(1e6, "Pa"), "1 MPa");
        assert_eq!(si(2.5e-7, "s"), "250 ns");
        assert_eq!(plain(0.30000000000000004), "0.3");
        assert_eq!(decade(-9), "10⁻⁹");
        assert!(is_exponent_notation("1.000e9") && is_exponent_notation("1e5"));
        assert!(!is_exponent_notation("Gel") && !is_exponent_notation("10⁵"));
    }
}
