//! The ratings CSV (docs/study-formats.md) as text: a header of `RATINGS_COLUMNS`, one row per rating.

use tmqa_study::{Rating, RATINGS_COLUMNS};

pub fn ratings_csv(ratings: &[Rating]) -> String {
    let mut text = RATINGS_COLUMNS.join(",");
    text.push('\n');
    for r in ratings {
        let fields = [&r.participant, &r.playlist, &r.trial, &r.stimulus, r.kind.as_str(), &r.score.to_string(), &r.time];
        let quoted: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        text.push_str(&quoted.join(","));
        text.push('\n');
    }
    text
}

/// RFC 4180 quoting, for the rare name with a comma, quote or line break.
fn csv_field(field: &str) -> String {
    if field.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tmqa_study::TrialKind;

    #[test]
    fn rows_follow_the_header_and_odd_names_are_quoted() {
        let rating = Rating {
            participant: "p1".into(),
            playlist: "p000".into(),
            trial: "t03".into(),
            stimulus: "a,\"b\"".into(),
            kind: TrialKind::GuHigh,
            score: 4,
            time: "2026-12-15T10:00:00.000Z".into(),
        };
        assert_eq!(
            ratings_csv(&[rating]),
            "participant,playlist,trial,stimulus,kind,score,time\np1,p000,t03,\"a,\"\"b\"\"\",gu_high,4,2026-12-15T10:00:00.000Z\n"
        );
    }
}
