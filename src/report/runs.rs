//! `racer plot`: the validations of `racer train --keep-best` runs against wall time, read from
//! their `--log` files (the lines `{"validation": {...}, "wall_s": …}`), as two panels: the
//! mean gym score and the share of laps completed on the validation tracks.

use super::{hstack, Canvas, LineChart, Series, PALETTE};

/// One validation of a run: when, and how the learner drove.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidationSample {
    /// Seconds since training started.
    pub wall_s: f64,
    /// Mean gym score on the validation tracks.
    pub gym_score: f64,
    /// Share of their laps completed, 0–1.
    pub laps_completed: f64,
}

/// The validation lines of a `--log` file; an error names the first line that is not JSON.
pub fn read_validations(log: &str) -> Result<Vec<ValidationSample>, String> {
    let mut out = Vec::new();
    for (i, line) in log.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: serde_json::Value =
            serde_json::from_str(line).map_err(|e| format!("line {}: not JSON ({e})", i + 1))?;
        let Some(p) = v.get("validation") else {
            continue;
        };
        let num = |x: Option<&serde_json::Value>, what: &str| {
            x.and_then(|x| x.as_f64())
                .ok_or_else(|| format!("line {}: validation without {what}", i + 1))
        };
        out.push(ValidationSample {
            wall_s: num(v.get("wall_s"), "wall_s")?,
            gym_score: num(p.get("gym_score"), "gym_score")?,
            laps_completed: num(p.get("laps_completed"), "laps_completed")?,
        });
    }
    Ok(out)
}

/// Gym score and laps completed against wall time (minutes), one series per named run.
pub fn validation_charts(runs: &[(String, Vec<ValidationSample>)]) -> Canvas {
    let mut gym = LineChart::new(
        "Validation gym score",
        "wall time, minutes",
        "mean gym score",
    );
    let mut laps = LineChart::new(
        "Validation laps completed",
        "wall time, minutes",
        "laps completed, %",
    );
    laps.y_range = Some((0.0, 100.0));
    for (i, (name, samples)) in runs.iter().enumerate() {
        let c = PALETTE[i % PALETTE.len()];
        let points = |f: &dyn Fn(&ValidationSample) -> f64| {
            samples.iter().map(|s| (s.wall_s / 60.0, f(s))).collect()
        };
        gym.series
            .push(Series::new(name.clone(), points(&|s| s.gym_score), c));
        laps.series.push(Series::new(
            name.clone(),
            points(&|s| 100.0 * s.laps_completed),
            c,
        ));
    }
    hstack(&[gym.render(700, 420), laps.render(700, 420)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_lines_are_read_and_episode_lines_skipped() {
        let log = r#"{"episode":0,"length":10}
{"validation":{"episodes":25,"gym_score":512.5,"laps_completed":0.25},"wall_s":30.0}

{"validation":{"episodes":50,"gym_score":900.0,"laps_completed":0.9},"wall_s":61.5}"#;
        let v = read_validations(log).unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[1].wall_s, 61.5);
        assert_eq!(v[0].laps_completed, 0.25);
        assert!(read_validations("{\"validation\":{}}")
            .unwrap_err()
            .contains("line 1"));
        assert!(read_validations("nope").unwrap_err().contains("not JSON"));
        // What `racer train --log` writes is what this reads.
        let point = crate::train::checkpoint::ValidationPoint {
            episodes: 5,
            gym_score: 300.0,
            laps_completed: 0.5,
        };
        let written = crate::train::progress::validation_line(&point, 12.0);
        let read = read_validations(&written.to_string()).unwrap();
        assert_eq!(
            read,
            vec![ValidationSample {
                wall_s: 12.0,
                gym_score: 300.0,
                laps_completed: 0.5,
            }]
        );
        let canvas = validation_charts(&[("seed 0".into(), v)]);
        assert_eq!(canvas.width(), 1400);
    }
}
