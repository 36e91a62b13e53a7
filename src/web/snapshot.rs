//! What the page draws of a running env, laid out as one flat `f64` buffer per frame: each car's
//! pose, its visited tiles and, for cars an agent drives, every ensemble member's proposed action
//! beside the combined one. The worker reads the buffer through a typed-array view of wasm
//! memory and posts a copy; the layout is named by [`CAR_VIEW_FIELDS`] so JavaScript never
//! hard-codes an offset.

use crate::agent::Policy;
use crate::config::features::{observe, FeatureSet, Normalisation};
use crate::config::preset::MAX_ENSEMBLE;
use crate::config::TrainError;
use crate::env::raster::crop_scene;
use crate::env::Env;

/// Names of the per-car entries, in buffer order, with units. Member actions follow as
/// `member_steer_k, member_axis_k` for k in 0..MAX_ENSEMBLE (only the first `members` are set).
pub const CAR_VIEW_FIELDS: [&str; 10] = [
    "x_m",
    "y_m",
    "angle_rad",
    "speed_m_per_s",
    "steer_angle_rad",
    "visited_tiles",
    "members",
    "mean_steer",
    "mean_axis",
    "speed_cap_m_per_s",
];

/// Numbers per car: the named fields, then two per possible member.
pub const CAR_VIEW_LEN: usize = CAR_VIEW_FIELDS.len() + 2 * MAX_ENSEMBLE;

/// The per-car field names, then `member_steer_k, member_axis_k` for every possible member: one
/// name per number of a car's view, so the page looks offsets up by name.
#[wasm_bindgen::prelude::wasm_bindgen(js_name = carViewFields)]
pub fn car_view_fields() -> Vec<String> {
    let mut names: Vec<String> = CAR_VIEW_FIELDS.iter().map(|s| s.to_string()).collect();
    for k in 0..MAX_ENSEMBLE {
        names.push(format!("member_steer_{k}"));
        names.push(format!("member_axis_{k}"));
    }
    names
}

/// Bytes of the agent's-eye picture: the CNN's 84 × 96 RGB crop of the 96 × 96 observation.
pub const SCENE_LEN: usize = 84 * 96 * 3;

/// Who proposes the actions shown for a car: an agent's policy with its features and scaling.
pub struct Proposer<'a> {
    /// The policy (member actions need `&mut` for the nets' scratch buffers).
    pub policy: &'a mut Policy,
    /// What it sees.
    pub features: FeatureSet,
    /// How it scales what it sees.
    pub normalisation: &'a Normalisation,
    /// The speed cap it drives with, m/s.
    pub speed_cap: Option<f64>,
}

/// The per-frame buffers: car views, and the agent's-eye picture when asked for.
#[derive(Default)]
pub struct CarView {
    /// CAR_VIEW_LEN numbers per car.
    pub buffer: Vec<f64>,
    /// SCENE_LEN bytes (empty until [`CarView::write_scene`] runs).
    pub scene: Vec<u8>,
    frame: Vec<u8>,
    raw: Vec<f32>,
    state: Vec<f32>,
}

impl CarView {
    /// Writes car `car` of `env`; `proposer` (if an agent drives it) adds its member actions.
    pub fn write_car(
        &mut self,
        env: &Env,
        car: usize,
        proposer: Option<Proposer<'_>>,
    ) -> Result<(), TrainError> {
        let needed = (car + 1) * CAR_VIEW_LEN;
        if self.buffer.len() < needed {
            self.buffer.resize(needed, 0.0);
        }
        let c = env.car(car);
        let p = c.position();
        let out = &mut self.buffer[car * CAR_VIEW_LEN..needed];
        out.fill(0.0);
        out[..7].copy_from_slice(&[
            p.x,
            p.y,
            c.angle(),
            c.speed(),
            c.steer_angle(),
            env.visited_count(car) as f64,
            0.0,
        ]);
        out[9] = f64::NAN;
        let Some(pr) = proposer else {
            return Ok(());
        };
        // The CNN acts on frames, not on a state vector: its car has no proposals to show.
        if matches!(pr.policy, Policy::Cnn(_)) {
            return Ok(());
        }
        let dim = pr.features.dim();
        self.raw.resize(dim, 0.0);
        self.state.resize(dim, 0.0);
        observe(env, car, pr.features, &mut self.raw);
        pr.normalisation.apply(&self.raw, &mut self.state);
        let k = pr.policy.members();
        let mut members = [0.0f32; 2 * MAX_ENSEMBLE];
        pr.policy
            .member_actions(&self.state, &mut members[..2 * k])?;
        let mean = pr.policy.combine(&members[..2 * k])?;
        out[6] = k as f64;
        out[7] = f64::from(mean[0]);
        out[8] = f64::from(mean[1]);
        out[9] = pr.speed_cap.unwrap_or(f64::NAN);
        for (slot, m) in out[CAR_VIEW_FIELDS.len()..]
            .iter_mut()
            .zip(&members[..2 * k])
        {
            *slot = f64::from(*m);
        }
        Ok(())
    }

    /// Keeps exactly `cars` car views.
    pub fn truncate(&mut self, cars: usize) {
        self.buffer.resize(cars * CAR_VIEW_LEN, 0.0);
    }

    /// Renders what car `car` sees (the 96 × 96 observation) and crops it to the CNN's 84 × 96.
    pub fn write_scene(&mut self, env: &Env, car: usize) -> Result<(), TrainError> {
        self.frame.resize(96 * 96 * 3, 0);
        self.scene.resize(SCENE_LEN, 0);
        env.observation(car, &mut self.frame)?;
        crop_scene(&self.frame, &mut self.scene).map_err(TrainError::Config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::preset::{Method, PolicyConfig};
    use crate::env::EnvConfig;

    #[test]
    fn views_hold_pose_and_every_member() {
        let env = Env::new(EnvConfig::default()).expect("defaults");
        let cfg = PolicyConfig {
            ensemble_size: 3,
            ..PolicyConfig::default()
        };
        let mut policy = Policy::new(&cfg, Method::Ensemble, 7, 1).expect("policy");
        let norm = Normalisation::for_features(FeatureSet::Paper);
        let mut view = CarView::default();
        view.write_car(
            &env,
            0,
            Some(Proposer {
                policy: &mut policy,
                features: FeatureSet::Paper,
                normalisation: &norm,
                speed_cap: Some(40.0),
            }),
        )
        .expect("writes");
        assert_eq!(view.buffer.len(), CAR_VIEW_LEN);
        assert_eq!(view.buffer[6], 3.0);
        assert_eq!(view.buffer[9], 40.0);
        let members = &view.buffer[CAR_VIEW_FIELDS.len()..];
        assert!(members[..6].iter().all(|a| a.abs() <= 1.0));
        assert!(members[6..].iter().all(|&a| a == 0.0));
        view.write_scene(&env, 0).expect("renders");
        assert_eq!(view.scene.len(), SCENE_LEN);
    }
}
