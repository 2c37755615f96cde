//! The real 3D-FUTURE tables: `ModelCategoryMapping.csv` + `Models.csv` (model
//! sizes), the furniture-size table built from them, and `model_info.json`.

use super::category_to_class;
use crate::DataError;
use hierrel_scene::RoomType;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Splits one CSV line (RFC 4180 quotes, no embedded newlines).
pub fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn parse_triple(s: &str) -> Option<[f64; 3]> {
    let v: Vec<f64> = s.split(',').filter(|t| !t.trim().is_empty()).filter_map(|t| t.trim().parse().ok()).collect();
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| [v[0], v[1], v[2]])
}

/// Full extents (x, y, z) in metres from a model's local bounding box. 3D-FUTURE
/// mixes units: a box whose largest extent is over 10 is in centimetres.
pub fn extents_in_metres(min: [f64; 3], max: [f64; 3]) -> [f64; 3] {
    let e = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    let scale = if e.iter().cloned().fold(0.0, f64::max) > 10.0 { 0.01 } else { 1.0 };
    [e[0] * scale, e[1] * scale, e[2] * scale]
}

/// One row of the real 3D-FUTURE statistics tables.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRecord {
    /// The 3D-FUTURE model id.
    pub model_id: String,
    /// The raw category string from `ModelCategoryMapping.csv`.
    pub category: String,
    /// Full extents (x, y, z) of the model's box, metres ([`extents_in_metres`]).
    pub extents: [f64; 3],
}

/// Reads `ModelCategoryMapping.csv` and `Models.csv` (the 3D-FRONT-ToolBox tables)
/// and joins them by model id. Rows with unparsable boxes are skipped and counted.
pub fn read_model_tables(mapping_csv: &Path, models_csv: &Path) -> Result<(Vec<ModelRecord>, usize), DataError> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| DataError::io(p, e));
    let mapping = read(mapping_csv)?;
    let mut category: BTreeMap<String, String> = BTreeMap::new();
    let mut lines = mapping.lines();
    let header = split_csv_line(lines.next().unwrap_or(""));
    let (Some(id_col), Some(cat_col)) =
        (header.iter().position(|h| h == "model_id"), header.iter().position(|h| h == "category"))
    else {
        return Err(DataError::field(mapping_csv, "header", "columns 'model_id' and 'category'"));
    };
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f = split_csv_line(line);
        if let (Some(id), Some(cat)) = (f.get(id_col), f.get(cat_col)) {
            category.insert(id.clone(), cat.clone());
        }
    }
    let models = read(models_csv)?;
    let mut lines = models.lines();
    let header = split_csv_line(lines.next().unwrap_or(""));
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(id_col), Some(min_col), Some(max_col)) = (col("id"), col("minPoint"), col("maxPoint")) else {
        return Err(DataError::field(models_csv, "header", "columns 'id', 'minPoint' and 'maxPoint'"));
    };
    let mut out = Vec::new();
    let mut skipped = 0;
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f = split_csv_line(line);
        let rec = (|| {
            let id = f.get(id_col)?;
            let min = parse_triple(f.get(min_col)?)?;
            let max = parse_triple(f.get(max_col)?)?;
            let cat = category.get(id)?;
            Some(ModelRecord { model_id: id.clone(), category: cat.clone(), extents: extents_in_metres(min, max) })
        })();
        match rec {
            Some(r) => out.push(r),
            None => skipped += 1,
        }
    }
    Ok((out, skipped))
}

/// Real furniture sizes per room type and class: full extents (x, y, z) in metres of
/// 3D-FUTURE models, the synthetic generator's size distributions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtentTable {
    /// Where the table was built from (free text, e.g. the tables' folder).
    pub source: String,
    /// room type name → class → extents.
    pub rooms: BTreeMap<String, BTreeMap<String, Vec<[f32; 3]>>>,
}

/// The table shipped in `assets/data/class_extents.json` (built by
/// `hierrel data size-table` from the real 3D-FUTURE tables).
pub fn shipped_extent_table() -> Result<ExtentTable, DataError> {
    let text = include_str!("../../../../assets/data/class_extents.json");
    serde_json::from_str(text)
        .map_err(|e| DataError::field(Path::new("assets/data/class_extents.json"), "rooms", &e.to_string()))
}

/// Builds the extent table: every model of a mapped category, with implausible
/// boxes (an extent under 2 cm or over 5 m) and the 2 % most extreme volumes at each
/// end dropped, at most `per_class` models per class (evenly spread by volume).
pub fn build_extent_table(records: &[ModelRecord], per_class: usize, source: &str) -> ExtentTable {
    let mut rooms = BTreeMap::new();
    for room in RoomType::ALL {
        let mut classes: BTreeMap<String, Vec<[f64; 3]>> = BTreeMap::new();
        for r in records {
            if let Some(c) = category_to_class(room, &r.category) {
                if r.extents.iter().all(|e| (0.02..=5.0).contains(e)) {
                    classes.entry(c.to_string()).or_default().push(r.extents);
                }
            }
        }
        let mut table = BTreeMap::new();
        for (c, mut v) in classes {
            v.sort_by(|a, b| (a[0] * a[1] * a[2]).total_cmp(&(b[0] * b[1] * b[2])));
            let cut = v.len() / 50;
            let v = &v[cut..v.len() - cut];
            let step = (v.len() as f64 / per_class.max(1) as f64).max(1.0);
            let picked: Vec<[f32; 3]> = (0..v.len().min(per_class))
                .map(|k| v[((k as f64 * step) as usize).min(v.len() - 1)])
                .map(|e| {
                    [
                        (e[0] * 1000.0).round() as f32 / 1000.0,
                        (e[1] * 1000.0).round() as f32 / 1000.0,
                        (e[2] * 1000.0).round() as f32 / 1000.0,
                    ]
                })
                .collect();
            table.insert(c, picked);
        }
        rooms.insert(room.name().to_string(), table);
    }
    ExtentTable { source: source.to_string(), rooms }
}

/// One entry of 3D-FUTURE's `model_info.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ModelInfo {
    /// The model id (its folder name under the 3D-FUTURE root).
    pub model_id: String,
    /// `super-category` (e.g. "Bed"); `None` when null or absent.
    #[serde(rename = "super-category", default)]
    pub super_category: Option<String>,
    /// The raw category (e.g. "King-size Bed"), mapped by [`category_to_class`];
    /// `None` when null or absent.
    #[serde(default)]
    pub category: Option<String>,
    /// The style tag; `None` when null or absent.
    #[serde(default)]
    pub style: Option<String>,
    /// The theme tag; `None` when null or absent.
    #[serde(default)]
    pub theme: Option<String>,
    /// The material tag; `None` when null or absent.
    #[serde(default)]
    pub material: Option<String>,
}

/// Reads `model_info.json` (a list of model entries; null values allowed).
pub fn read_model_info(path: &Path) -> Result<Vec<ModelInfo>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_model_info(&text, path)
}

/// [`read_model_info`] on text already read; `path` names it in errors.
pub fn parse_model_info(text: &str, path: &Path) -> Result<Vec<ModelInfo>, DataError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| DataError::field(path, "(json)", &e.to_string()))?;
    parse_model_list(path, v)
}

fn parse_model_list(path: &Path, v: serde_json::Value) -> Result<Vec<ModelInfo>, DataError> {
    let serde_json::Value::Array(items) = v else {
        return Err(DataError::field(path, "(top level)", "a JSON list of models"));
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, item)| {
            serde_json::from_value(item).map_err(|e| DataError::field(path, &format!("[{i}]"), &e.to_string()))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_and_units() {
        let f = split_csv_line(r#"abc,"0, 0, 1",0,"-1.5,0.,-2","1.5,1,2""#);
        assert_eq!(f.len(), 5);
        assert_eq!(f[1], "0, 0, 1");
        let e = extents_in_metres(parse_triple(&f[3]).expect("min"), parse_triple(&f[4]).expect("max"));
        assert_eq!(e, [3.0, 1.0, 4.0]);
        let cm = extents_in_metres([-100.0, 0.0, -50.0], [100.0, 80.0, 50.0]);
        assert_eq!(cm, [2.0, 0.8, 1.0]);
        assert!(parse_triple(",13.283,190.1016,13.283").is_some());
    }
}
