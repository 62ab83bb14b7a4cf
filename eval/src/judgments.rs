//! Reading judgments.csv files and matching each row to an image of the dataset's unreliable
//! split. A judgment names its image relative to the *source* folder (`images/u_0003.png`);
//! the dataset renames and regroups images (`images/unreliable/u_0003.png`) but keeps the
//! source id, so a row is matched by exact path, then by source id, then by file name, then by
//! file stem = source id.

use super::score::Judgments;
use super::unreliable::Judged;
use anyhow::Result;
use corridor_augment::source_id_of;
use corridor_schema::judgment::read_judgments;
use corridor_schema::{JudgmentRow, MetadataRow, Split};
use std::collections::HashMap;
use std::path::Path;

fn file_name(p: &str) -> &str {
    p.rsplit(['/', '\\']).next().unwrap_or(p)
}

fn stem(p: &str) -> &str {
    let f = file_name(p);
    f.rsplit_once('.').map_or(f, |(s, _)| s)
}

/// Match rows to the unreliable split of `metadata`; keys of the result are metadata file names.
pub fn match_judgments(rows: &[JudgmentRow], metadata: &[MetadataRow]) -> Judgments {
    let unreliable: Vec<&MetadataRow> = metadata.iter().filter(|r| r.split == Split::Unreliable).collect();
    let mut by_path: HashMap<&str, &str> = HashMap::new();
    let mut by_name: HashMap<&str, &str> = HashMap::new();
    let mut by_source: HashMap<&str, &str> = HashMap::new();
    for r in &unreliable {
        by_path.insert(&r.file_name, &r.file_name);
        by_name.insert(file_name(&r.file_name), &r.file_name);
        by_source.insert(&r.source_id, &r.file_name);
    }
    let mut judged = Vec::with_capacity(rows.len());
    let mut unmatched = 0;
    for j in rows {
        let key = by_path
            .get(j.image.as_str())
            .or_else(|| by_source.get(source_id_of(&j.image).as_str()))
            .or_else(|| by_name.get(file_name(&j.image)))
            .or_else(|| by_source.get(stem(&j.image)));
        match key {
            Some(k) => judged.push(Judged {
                image: (*k).to_string(),
                annotator: j.annotator.clone(),
                pass: j.pass,
                choice: j.choice,
            }),
            None => unmatched += 1,
        }
    }
    Judgments { judged, n_rows: rows.len(), n_unmatched: unmatched }
}

/// Read every judgments file (errors name the file and line) and match them all.
pub fn load(paths: &[&Path], metadata: &[MetadataRow]) -> Result<Judgments> {
    let mut rows = Vec::new();
    for p in paths {
        rows.extend(read_judgments(p)?);
    }
    Ok(match_judgments(&rows, metadata))
}

#[cfg(test)]
mod tests {
    use super::*;
    use corridor_schema::{Choice, Noise};

    fn meta(file_name: &str, source_id: &str, split: Split) -> MetadataRow {
        MetadataRow {
            file_name: file_name.into(),
            omega: None,
            source_id: source_id.into(),
            noise: Noise::Clean,
            noise_params: "{}".into(),
            split,
            fold: None,
        }
    }

    fn row(image: &str) -> JudgmentRow {
        JudgmentRow {
            image: image.into(),
            annotator: "a".into(),
            pass: 1,
            choice: Choice::Left,
            reaction_ms: 500,
            block_seed: 1,
            time: "2026-01-01T00:00:00Z".into(),
        }
    }

    #[test]
    fn judgments_match_by_path_name_or_source_and_others_are_counted() {
        let md = vec![
            meta("images/unreliable/u1.png", "u1", Split::Unreliable),
            meta("images/unreliable/x.png", "src_7", Split::Unreliable),
            meta("images/sub~u2__clean.png", "sub/u2", Split::Unreliable),
            meta("images/test/t1.png", "t1", Split::Test),
        ];
        let rows = [
            row("images/unreliable/u1.png"), // exact
            row("images/u1.png"),            // same file name
            row("images/src_7.jpg"),         // stem = source id
            row("images/sub/u2.jpg"),        // source id of a nested image
            row("images/t1.png"),            // a test image: not unreliable
            row("nowhere.png"),
        ];
        let j = match_judgments(&rows, &md);
        let keys: Vec<&str> = j.judged.iter().map(|x| x.image.as_str()).collect();
        assert_eq!(
            keys,
            [
                "images/unreliable/u1.png",
                "images/unreliable/u1.png",
                "images/unreliable/x.png",
                "images/sub~u2__clean.png"
            ]
        );
        assert_eq!((j.n_rows, j.n_unmatched), (6, 2));
    }
}
