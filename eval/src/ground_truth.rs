//! The annotated vanishing points behind the labels, for the x_v comparison in pixels.
//!
//! A dataset carries only ω; the VP a person marked lives in the source's annotation journal.
//! Given the journal, each source id gets the VP's u as a fraction of the image width (noisy
//! copies share their source's geometry, and a fraction survives any resize).

use anyhow::Result;
use corridor_augment::source_id_of;
use corridor_core::label::marks_to_pixels;
use corridor_schema::{Status, read_journal};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Source id → u_vp / width, averaged over annotators, from the annotated records of the
/// journal (the last record per image and annotator; unreadable lines and marks are skipped —
/// `corridor build` already reported them).
pub fn annotated_vp_fraction(journal: &Path) -> Result<HashMap<String, f64>> {
    let j = read_journal(journal)?;
    let mut sums: BTreeMap<String, (f64, u32)> = BTreeMap::new();
    for (_, r) in j.latest().into_values() {
        if r.status != Status::Annotated || r.width == 0 {
            continue;
        }
        if let Ok((vp, _)) = marks_to_pixels(r)
            && vp.u.is_finite()
        {
            let e = sums.entry(source_id_of(&r.image)).or_insert((0.0, 0));
            e.0 += vp.u / f64::from(r.width);
            e.1 += 1;
        }
    }
    Ok(sums.into_iter().map(|(k, (s, n))| (k, s / f64::from(n))).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vp_fractions_average_annotators_and_skip_unreliable() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("annotations.jsonl");
        let rec = |image: &str, who: &str, status: &str, vp: f64| {
            let marks =
                if status == "annotated" { format!(",\"vp\":[{vp},50],\"median\":[{vp},100]") } else { String::new() };
            format!(
                "{{\"schema_version\":1,\"image\":\"{image}\",\"sha256\":\"{}\",\"width\":200,\"height\":100,\
\"annotator\":\"{who}\",\"time\":\"2026-01-01T00:00:00Z\",\"status\":\"{status}\"{marks}}}\n",
                "0".repeat(64)
            )
        };
        let text = rec("images/a.png", "x", "annotated", 100.0)
            + &rec("images/a.png", "y", "annotated", 140.0)
            + &rec("images/u.png", "x", "unreliable", 0.0);
        std::fs::write(&p, text).unwrap();
        let f = annotated_vp_fraction(&p).unwrap();
        assert_eq!(f.len(), 1, "{f:?}");
        assert!((f["a"] - 0.6).abs() < 1e-12);
    }
}
