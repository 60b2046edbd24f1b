//! The packing format, a contract other tools rely on:
//!
//! - `NAME.csv`: header `id,x,y,z,r`, metres, ids positive and unique, positions need not be wrapped;
//! - `NAME.json` beside it: either `"L": [Lx, Ly, Lz]` (orthorhombic cell, corner at the origin) or
//!   `"h": [[ax,ay,az],[bx,by,bz],[cx,cy,cz]]` (the three cell vectors). Other keys are metadata,
//!   kept when the packing is rewritten;
//! - a 2D packing's sidecar has `"dim": 2` and `"L": [Lx, Ly]` or a 2x2 `"h"` (see `io::plane`).
//!
//! Reading checks everything a simulation relies on and names the file, line and field at fault.

use super::{write_atomic, InputError};
use crate::space::Cell;
pub use crossdem_engine::packing::Packing;
use nalgebra::Vector3;
use serde_json::{Map, Value};
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The CSV columns, in the order they are written.
pub const COLUMNS: [&str; 5] = ["id", "x", "y", "z", "r"];

/// The JSON sidecar path of a packing CSV: `NAME.csv` -> `NAME.json`.
pub fn sidecar_path(csv: &Path) -> PathBuf {
    csv.with_extension("json")
}

/// The packing files (`NAME.csv` + `NAME.json`) of the engine's plain [`Packing`].
pub trait PackingFile: Sized {
    /// Read `NAME.csv` and its sidecar `NAME.json`.
    fn read(csv_path: &Path) -> Result<Self, InputError>;
    /// Write `NAME.csv` and `NAME.json` atomically; an orthorhombic cell is written as `L`.
    fn write(&self, csv_path: &Path) -> std::io::Result<()>;
}

impl PackingFile for Packing {
    fn read(csv_path: &Path) -> Result<Packing, InputError> {
        let (ids, pos, radius) = read_csv(csv_path)?;
        let json_path = sidecar_path(csv_path);
        let r_max = radius.iter().cloned().fold(0.0, f64::max);
        let (cell, meta) = read_sidecar(&json_path, r_max)?;
        let p = Packing {
            ids,
            pos,
            radius,
            cell,
            meta,
        };
        let key = if p.meta.contains_key("L") || p.cell.is_orthorhombic() {
            "L"
        } else {
            "h"
        };
        check_cell(&p, &json_path, key)?;
        if p.dim() == 2 {
            super::plane::check_plane(csv_path, &p.ids, &p.pos)?;
        }
        Ok(p)
    }

    fn write(&self, csv_path: &Path) -> std::io::Result<()> {
        let mut csv = String::with_capacity(64 * self.len() + 16);
        csv.push_str("id,x,y,z,r\n");
        for i in 0..self.len() {
            let p = &self.pos[i];
            let _ = writeln!(
                csv,
                "{},{:e},{:e},{:e},{:e}",
                self.ids[i], p.x, p.y, p.z, self.radius[i]
            );
        }
        let mut obj = Map::new();
        if self.dim() == 2 {
            let (k, v) = super::plane::cell_json(&self.cell);
            obj.insert(k.into(), v);
        } else if self.cell.is_orthorhombic() {
            let h = self.cell.matrix();
            obj.insert(
                "L".into(),
                serde_json::json!([h[(0, 0)], h[(1, 1)], h[(2, 2)]]),
            );
        } else {
            obj.insert("h".into(), serde_json::json!(self.cell.vectors()));
        }
        for (k, v) in &self.meta {
            if k != "L" && k != "h" {
                obj.insert(k.clone(), v.clone());
            }
        }
        let json =
            serde_json::to_string_pretty(&Value::Object(obj)).expect("JSON of plain values") + "\n";
        if let Some(dir) = csv_path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        write_atomic(&sidecar_path(csv_path), json.as_bytes())?;
        write_atomic(csv_path, csv.as_bytes())
    }
}

/// Refuse a cell thinner than two largest diameters (a grain would touch its own image), naming
/// the file and the field (`key`) that gave the cell.
pub(crate) fn check_cell(p: &Packing, path: &Path, key: &str) -> Result<(), InputError> {
    let d = 2.0 * p.max_radius();
    let w = p.cell.perpendicular_widths();
    for (k, wk) in w.iter().enumerate().take(p.dim()) {
        if *wk < 2.0 * d {
            return Err(InputError::field(
                path,
                key,
                format!(
                    "cell width {wk:e} m along cell vector {k} is thinner than two largest diameters ({:e} m)",
                    2.0 * d
                ),
            ));
        }
    }
    Ok(())
}

type Columns = (Vec<u64>, Vec<Vector3<f64>>, Vec<f64>);

/// The position of each of [`COLUMNS`] in the header (line 1), every one present exactly once.
fn header_columns(path: &Path, rdr: &mut csv::Reader<&[u8]>) -> Result<[usize; 5], InputError> {
    let header = rdr
        .headers()
        .map_err(|e| InputError::at(path, 1, "header", format!("unreadable header: {e}")))?
        .clone();
    let mut col = [usize::MAX; 5];
    for (k, name) in header.iter().enumerate() {
        match COLUMNS.iter().position(|c| *c == name) {
            Some(c) if col[c] == usize::MAX => col[c] = k,
            Some(_) => return Err(InputError::at(path, 1, name, "column appears twice")),
            None => {
                return Err(InputError::at(
                    path,
                    1,
                    name,
                    "unknown column: the header must be id,x,y,z,r",
                ))
            }
        }
    }
    if let Some(missing) = (0..5).find(|c| col[*c] == usize::MAX) {
        return Err(InputError::at(
            path,
            1,
            COLUMNS[missing],
            "missing column: the header must be id,x,y,z,r",
        ));
    }
    Ok(col)
}

fn read_csv(path: &Path) -> Result<Columns, InputError> {
    let text =
        std::fs::read(path).map_err(|e| InputError::file(path, format!("cannot read: {e}")))?;
    if text.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(InputError::file(
            path,
            "empty file: expected the header id,x,y,z,r",
        ));
    }
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.as_slice());
    let col = header_columns(path, &mut rdr)?;
    let (mut ids, mut pos, mut rad) = (Vec::new(), Vec::new(), Vec::new());
    let mut seen = HashSet::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map(|p| p.line() as usize).unwrap_or(0);
            InputError::at(path, line, "record", format!("unreadable record: {e}"))
        })?;
        let line = rec.position().map(|p| p.line() as usize).unwrap_or(0);
        if rec.len() == 1 && rec.get(0) == Some("") {
            continue; // a blank line
        }
        if rec.len() != 5 {
            let what = if rec.len() > 5 {
                "extra fields"
            } else {
                "missing fields"
            };
            return Err(InputError::at(
                path,
                line,
                "record",
                format!("{what}: {} values, expected 5", rec.len()),
            ));
        }
        let num = |c: usize| -> Result<f64, InputError> {
            let s = &rec[col[c]];
            let v: f64 = s.parse().map_err(|_| {
                InputError::at(path, line, COLUMNS[c], format!("not a number: {s:?}"))
            })?;
            if !v.is_finite() {
                return Err(InputError::at(
                    path,
                    line,
                    COLUMNS[c],
                    format!("not finite: {s:?}"),
                ));
            }
            Ok(v)
        };
        let id_s = &rec[col[0]];
        let id = match id_s.parse::<u64>() {
            Ok(v) if v > 0 => v,
            _ => {
                return Err(InputError::at(
                    path,
                    line,
                    "id",
                    format!("id must be a positive integer, got {id_s:?}"),
                ))
            }
        };
        if !seen.insert(id) {
            return Err(InputError::at(
                path,
                line,
                "id",
                format!("duplicate id {id}"),
            ));
        }
        let r = num(4)?;
        if r <= 0.0 {
            return Err(InputError::at(
                path,
                line,
                "r",
                format!("radius must be > 0, got {r}"),
            ));
        }
        ids.push(id);
        pos.push(Vector3::new(num(1)?, num(2)?, num(3)?));
        rad.push(r);
    }
    if ids.is_empty() {
        return Err(InputError::file(
            path,
            "no particles: the file has a header but no rows",
        ));
    }
    // the columns grew by doubling: up to half of each would stay unused for the packing's life
    ids.shrink_to_fit();
    pos.shrink_to_fit();
    rad.shrink_to_fit();
    Ok((ids, pos, rad))
}

fn read_sidecar(path: &Path, r_max: f64) -> Result<(Cell, Map<String, Value>), InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        InputError::file(path, format!("cannot read the packing's JSON sidecar: {e}"))
    })?;
    let v: Value = serde_json::from_str(&text).map_err(|e| InputError {
        file: path.to_path_buf(),
        line: Some(e.line()),
        field: None,
        message: format!("invalid JSON: {e}"),
    })?;
    let Value::Object(meta) = v else {
        return Err(InputError::file(
            path,
            "the sidecar must be a JSON object with \"L\" or \"h\"",
        ));
    };
    if super::plane::sidecar_dim(path, &meta)? == 2 {
        let cell = super::plane::read_cell(path, &meta, r_max)?;
        return Ok((cell, without_cell(meta)));
    }
    let numbers = |key: &str, v: &Value, n: usize| -> Result<Vec<f64>, InputError> {
        let arr = v.as_array().filter(|a| a.len() == n).ok_or_else(|| {
            InputError::field(path, key, format!("must be an array of {n} numbers"))
        })?;
        arr.iter()
            .map(|x| {
                x.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
                    InputError::field(path, key, format!("not a finite number: {x}"))
                })
            })
            .collect()
    };
    let cell = match (meta.get("L"), meta.get("h")) {
        (Some(_), Some(_)) => {
            return Err(InputError::field(
                path,
                "L",
                "give either \"L\" or \"h\", not both",
            ))
        }
        (None, None) => {
            return Err(InputError::field(
                path,
                "L",
                "missing: the sidecar needs \"L\" or \"h\"",
            ))
        }
        (Some(l), None) => {
            let l = numbers("L", l, 3)?;
            if l.iter().any(|x| *x <= 0.0) {
                return Err(InputError::field(
                    path,
                    "L",
                    format!("cell lengths must be > 0, got {l:?}"),
                ));
            }
            Cell::orthorhombic([l[0], l[1], l[2]]).map_err(|e| InputError::field(path, "L", e))?
        }
        (None, Some(h)) => {
            let rows = h.as_array().filter(|a| a.len() == 3).ok_or_else(|| {
                InputError::field(
                    path,
                    "h",
                    "must be three cell vectors [[ax,ay,az],[bx,by,bz],[cx,cy,cz]]",
                )
            })?;
            let mut v = [[0.0; 3]; 3];
            for (k, row) in rows.iter().enumerate() {
                let r = numbers("h", row, 3)?;
                v[k] = [r[0], r[1], r[2]];
            }
            Cell::from_vectors(v).map_err(|e| InputError::field(path, "h", e))?
        }
    };
    Ok((cell, without_cell(meta)))
}

/// The sidecar's keys other than the cell's.
fn without_cell(meta: Map<String, Value>) -> Map<String, Value> {
    meta.into_iter()
        .filter(|(k, _)| k != "L" && k != "h")
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(dir: &Path, csv: &str, json: &str) -> PathBuf {
        let p = dir.join("p.csv");
        std::fs::write(&p, csv).unwrap();
        std::fs::write(dir.join("p.json"), json).unwrap();
        p
    }

    const GOOD: &str = "id,x,y,z,r\n1,0,0,0,1e-4\n2,5e-4,0,0,1e-4\n";

    #[test]
    fn round_trip_keeps_bits_and_metadata() {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), GOOD, r#"{"L":[1e-3,1e-3,1e-3],"note":"kept"}"#);
        let mut pk = Packing::read(&p).unwrap();
        pk.pos[0].x = 0.1 + 0.2;
        let q = d.path().join("q.csv");
        pk.write(&q).unwrap();
        let back = Packing::read(&q).unwrap();
        assert_eq!(back, pk);
        assert_eq!(back.meta["note"], "kept");
    }

    fn err(csv: &str, json: &str) -> String {
        let d = tempfile::tempdir().unwrap();
        let p = write(d.path(), csv, json);
        Packing::read(&p).unwrap_err().to_string()
    }

    #[test]
    fn bad_input_names_line_and_field() {
        let j = r#"{"L":[1e-3,1e-3,1e-3]}"#;
        assert!(err("id,x,y,r\n1,0,0,1\n", j).contains("field `z`: missing column"));
        assert!(err("id,x,y,z,r\n1,0,a,0,1e-4\n", j).contains(":2: field `y`: not a number"));
        assert!(err("id,x,y,z,r\n1,0,0,0,1e-4,7\n", j).contains(":2: field `record`: extra fields"));
        assert!(err("", j).contains("empty file"));
        assert!(err("id,x,y,z,r\n", j).contains("no particles"));
        assert!(err("id,x,y,z,r\n1,NaN,0,0,1e-4\n", j).contains("field `x`: not finite"));
        assert!(err("id,x,y,z,r\n1,inf,0,0,1e-4\n", j).contains("field `x`: not finite"));
        assert!(err("id,x,y,z,r\n1,0,0,0,-1e-4\n", j).contains(":2: field `r`: radius must be > 0"));
        assert!(err("id,x,y,z,r\n1,0,0,0,1e-4\n1,0,0,0,1e-4\n", j)
            .contains(":3: field `id`: duplicate id 1"));
        assert!(err(GOOD, "{}").contains("field `L`: missing"));
        assert!(err(GOOD, r#"{"L":[1e-3,0,1e-3]}"#).contains("field `L`: cell lengths must be > 0"));
        assert!(err(GOOD, r#"{"h":[[1e-3,0,0],[1e-3,0,0],[0,0,1e-3]]}"#)
            .contains("field `h`: cell matrix is singular"));
        assert!(
            err(GOOD, r#"{"L":[3e-4,1e-3,1e-3]}"#).contains("thinner than two largest diameters")
        );
        assert!(err(GOOD, "{\"L\":\n[1,").contains("p.json:2: invalid JSON"));
    }
}
