//! What a training run reports as it goes: the lines of its log (`racer train --log`), one JSON
//! object per episode and one per validation, and the recent means its progress line shows.
//! The validation lines are what `report::runs::read_validations` reads back for `racer plot`.

use serde_json::Value;

use super::checkpoint::ValidationPoint;
use super::episode::EpisodeLog;
use super::trainer::Trainer;

/// The log line of an episode that has just ended: its [`EpisodeLog`] plus where the run
/// stood, `total_steps` (env steps), `updates` and `wall_s` (seconds since training started).
pub fn episode_line(log: &EpisodeLog, training: &Trainer, wall_s: f64) -> Value {
    let mut line = crate::json::to_value(log);
    line["total_steps"] = training.total_steps().into();
    line["updates"] = training.updates().into();
    line["wall_s"] = wall_s.into();
    line
}

/// The log line of a validation made `wall_s` seconds after training started:
/// `{"validation": {...}, "wall_s": …}`.
pub fn validation_line(point: &ValidationPoint, wall_s: f64) -> Value {
    let mut line = serde_json::Map::new();
    line.insert("validation".into(), crate::json::to_value(point));
    line.insert("wall_s".into(), wall_s.into());
    Value::Object(line)
}

/// Mean stage reward and mean length of the last `n` episodes of `history` up to and including
/// episode `episode` (fewer at the start; a chunk of steps may have ended several episodes
/// since). Both are 0 when there are none.
pub fn recent_means(history: &[EpisodeLog], episode: u32, n: usize) -> (f64, f64) {
    let upto = (episode as usize + 1).min(history.len());
    let tail = &history[upto.saturating_sub(n)..upto];
    let count = tail.len().max(1) as f64;
    let reward = tail.iter().map(|l| l.stage_reward).sum::<f64>() / count;
    let length = tail.iter().map(|l| l.length as f64).sum::<f64>() / count;
    (reward, length)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};
    use crate::env::Termination;

    fn log(episode: u32, stage_reward: f64, length: u32) -> EpisodeLog {
        EpisodeLog {
            episode,
            stage: 1,
            stage_reward,
            f1_terms: [0.0; 4],
            gym_score: 0.0,
            length,
            mean_speed: 0.0,
            tiles_fraction: 0.0,
            termination: Termination::Grass,
            speed_cap: None,
            noise_sigma: 0.0,
        }
    }

    #[test]
    fn an_episode_line_is_its_log_and_where_the_run_stood() {
        let mut t = Trainer::new(TrainConfig::preset(Method::Sensor)).unwrap();
        t.run(5).unwrap();
        let line = episode_line(&log(3, 10.0, 7), &t, 2.5);
        assert_eq!(line["episode"], 3);
        assert_eq!(line["length"], 7);
        assert_eq!(line["total_steps"], 5);
        assert_eq!(line["updates"], t.updates());
        assert_eq!(line["wall_s"], 2.5);
        let point = ValidationPoint {
            episodes: 1,
            gym_score: -80.5,
            laps_completed: 0.25,
        };
        assert_eq!(
            validation_line(&point, 3.0).to_string(),
            r#"{"validation":{"episodes":1,"gym_score":-80.5,"laps_completed":0.25},"wall_s":3.0}"#
        );
    }

    #[test]
    fn recent_means_cover_the_last_n_episodes_up_to_the_one_named() {
        let h = [log(0, 1.0, 10), log(1, 2.0, 20), log(2, 6.0, 60)];
        assert_eq!(recent_means(&h, 2, 2), (4.0, 40.0));
        assert_eq!(recent_means(&h, 1, 2), (1.5, 15.0));
        // Fewer than n so far, and an episode past the history: what there is.
        assert_eq!(recent_means(&h, 0, 20), (1.0, 10.0));
        assert_eq!(recent_means(&h, 9, 20), (3.0, 30.0));
        assert_eq!(recent_means(&[], 0, 20), (0.0, 0.0));
    }
}
