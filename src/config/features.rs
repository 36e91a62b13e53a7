//! What the nets see and what their outputs do: the state features (the paper's 7 sensors,
//! optionally with lookahead sensors that are *not* in the paper), read from the env by
//! [`observe`] and normalised by [`Normalisation`], and the mapping from the actor's two outputs
//! to the environment's [steer, gas, brake].

use crate::json::{FromJson, ToJson};

use crate::env::consts::TRACK_WIDTH;
use crate::env::sensors::{wrap_pi, Lookahead};
use crate::env::{Action, Env};

/// Which sensors feed the nets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson, FromJson)]
#[json(rename_all = "lowercase")]
pub enum FeatureSet {
    /// The paper's 7 sensors (§III-A).
    Paper,
    /// The 7 sensors plus, for each distance in [`LOOKAHEAD_DISTANCES_M`], the centre line's
    /// heading change and lateral offset there. Not in the paper: the 7 sensors cannot see a
    /// bend coming, these can.
    Lookahead,
    /// What the laps recipe drives on (ours, not the paper's): the 7 sensors, the car's own
    /// motion (forward and sideways speed in the car frame, m/s, and yaw rate, rad/s, which say
    /// whether it is sliding) and the centre line at each distance in
    /// [`TRACK_LOOKAHEAD_DISTANCES_M`] (heading change and lateral offset), far enough ahead to
    /// brake for a bend at full speed.
    Track,
}

impl std::str::FromStr for FeatureSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "paper" => Ok(FeatureSet::Paper),
            "lookahead" => Ok(FeatureSet::Lookahead),
            "track" => Ok(FeatureSet::Track),
            _ => Err(format!(
                "unknown feature set '{}' (expected paper, lookahead or track)",
                crate::text::excerpt(s)
            )),
        }
    }
}

/// Distances ahead along the centre line for the lookahead sensors, m.
pub const LOOKAHEAD_DISTANCES_M: [f64; 4] = [10.0, 20.0, 40.0, 70.0];

/// Distances ahead along the centre line for the [`FeatureSet::Track`] sensors, m: dense near
/// the car for steering, out to 150 m (about 2 s at top speed) for braking.
pub const TRACK_LOOKAHEAD_DISTANCES_M: [f64; 12] = [
    5.0, 10.0, 15.0, 20.0, 30.0, 40.0, 50.0, 65.0, 80.0, 100.0, 125.0, 150.0,
];

/// Features of [`FeatureSet::Track`] between the 7 sensors and the lookahead pairs: forward
/// speed, sideways speed, yaw rate.
pub const MOTION_FEATURES: usize = 3;

every_variant!(
    /// Every feature set, the paper's first.
    FeatureSet: Paper, Lookahead, Track
);

impl FeatureSet {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            FeatureSet::Paper => "paper",
            FeatureSet::Lookahead => "lookahead",
            FeatureSet::Track => "track",
        }
    }

    /// Width of the state vector.
    pub fn dim(self) -> usize {
        match self {
            FeatureSet::Paper => 7,
            FeatureSet::Lookahead => 7 + 2 * LOOKAHEAD_DISTANCES_M.len(),
            FeatureSet::Track => 7 + MOTION_FEATURES + 2 * TRACK_LOOKAHEAD_DISTANCES_M.len(),
        }
    }
}

/// Fixed per-feature affine normalisation `(x − offset) · scale`, stored in agent files so a
/// loaded agent sees exactly what it was trained on.
#[derive(Clone, Debug, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct Normalisation {
    /// Subtracted first.
    pub offset: Vec<f32>,
    /// Then multiplied.
    pub scale: Vec<f32>,
}

impl Normalisation {
    /// The fixed scales, from docs/env.md's units, that bring each feature to roughly [−1, 1]:
    /// headings /π (car_angle is wrapped to (−π, π] first), angle_difference /(π/4)
    /// (a quarter turn off the road direction is already a crash), flags as 0/1, distances
    /// to the edges centred on the half-width and divided by it (so ±1 at the edges), speed
    /// /50 m/s (half the 100 m/s cap); lookahead heading changes /(π/2) and offsets /30 m. The
    /// track set: forward speed /50 m/s, sideways /10 m/s, yaw rate /2 rad/s, and the offset at
    /// distance d divided by d/2 + 5 m (a far point can lie much further aside than a near one).
    pub fn for_features(set: FeatureSet) -> Normalisation {
        let pi = core::f32::consts::PI;
        let w = TRACK_WIDTH as f32;
        let mut offset = vec![0.0, 0.0, 0.0, 0.0, w, w, 0.0];
        let mut scale = vec![1.0 / pi, 4.0 / pi, 1.0, 1.0, 1.0 / w, 1.0 / w, 1.0 / 50.0];
        match set {
            FeatureSet::Paper => {}
            FeatureSet::Lookahead => {
                for _ in LOOKAHEAD_DISTANCES_M {
                    offset.extend([0.0, 0.0]);
                    scale.extend([2.0 / pi, 1.0 / 30.0]);
                }
            }
            FeatureSet::Track => {
                offset.extend([0.0; MOTION_FEATURES]);
                scale.extend([1.0 / 50.0, 1.0 / 10.0, 1.0 / 2.0]);
                for d in TRACK_LOOKAHEAD_DISTANCES_M {
                    offset.extend([0.0, 0.0]);
                    scale.extend([2.0 / pi, 1.0 / (0.5 * d as f32 + 5.0)]);
                }
            }
        }
        Normalisation { offset, scale }
    }

    /// Width of the vectors it normalises.
    pub fn dim(&self) -> usize {
        self.scale.len()
    }

    /// Checks that it fits `set` and holds only finite numbers (for loaded files).
    pub fn validate(&self, set: FeatureSet) -> Result<(), String> {
        if self.offset.len() != set.dim() || self.scale.len() != set.dim() {
            return Err(format!(
                "normalisation has {} offsets and {} scales, the {:?} feature set needs {}",
                self.offset.len(),
                self.scale.len(),
                set,
                set.dim()
            ));
        }
        if self
            .offset
            .iter()
            .chain(&self.scale)
            .any(|v| !v.is_finite())
        {
            return Err("normalisation holds a non-finite number".into());
        }
        Ok(())
    }

    /// Normalises `raw` into `out` (same length).
    pub fn apply(&self, raw: &[f32], out: &mut [f32]) {
        for (((o, x), off), s) in out.iter_mut().zip(raw).zip(&self.offset).zip(&self.scale) {
            *o = (x - off) * s;
        }
    }
}

/// Raw (unnormalised) features of car `car` into `out`.
pub fn observe(env: &Env, car: usize, features: FeatureSet, out: &mut [f32]) {
    let s = env.sensors(car);
    out[..7].copy_from_slice(&s.to_array());
    // The paper's car_angle is a global heading in [0, 2π); wrapped to (−π, π] it is continuous
    // around north, which f1 also assumes.
    out[0] = wrap_pi(s.car_angle) as f32;
    let write_pairs = |out: &mut [f32], ahead: &[Lookahead]| {
        for (pair, l) in out.chunks_exact_mut(2).zip(ahead) {
            pair[0] = l.heading_change as f32;
            pair[1] = l.lateral_m as f32;
        }
    };
    match features {
        FeatureSet::Paper => {}
        FeatureSet::Lookahead => {
            let ahead = s.lookahead(env.track(), &LOOKAHEAD_DISTANCES_M);
            write_pairs(&mut out[7..], &ahead);
        }
        FeatureSet::Track => {
            let car = env.car(car);
            let (sin, cos) = (libm::sin(s.hull_angle), libm::cos(s.hull_angle));
            let v = car.velocity();
            // The car frame of Sensors::lookahead: forward (−sin, cos), right (cos, sin).
            out[7] = (-v.x * sin + v.y * cos) as f32;
            out[8] = (v.x * cos + v.y * sin) as f32;
            out[9] = car.angular_velocity() as f32;
            let m = 7 + MOTION_FEATURES;
            let ahead = s.lookahead(env.track(), &TRACK_LOOKAHEAD_DISTANCES_M);
            write_pairs(&mut out[m..], &ahead);
        }
    }
}

/// Maps the actor's two outputs in [−1, 1] onto the environment's action. Output 0 is steer
/// (+1 = right, as gym's action). Output 1 is one gas/brake axis: positive is gas, negative is
/// brake, so the net cannot press both at once. Then [`speed_capped`].
pub fn to_env_action(out: [f32; 2], speed_m_per_s: f64, speed_cap: Option<f64>) -> Action {
    let steer = (out[0] as f64).clamp(-1.0, 1.0);
    let axis = (out[1] as f64).clamp(-1.0, 1.0);
    let (gas, brake) = if axis >= 0.0 {
        (axis, 0.0)
    } else {
        (0.0, -axis)
    };
    speed_capped(Action { steer, gas, brake }, speed_m_per_s, speed_cap)
}

/// `speed_cap` (the paper's bootstrapping speed limit, §III-B): while the car is faster than
/// the cap, the gas is cut to 0. The one place the cap acts, for agents and for the Python
/// binding's env alike.
pub fn speed_capped(action: Action, speed_m_per_s: f64, speed_cap: Option<f64>) -> Action {
    match speed_cap {
        Some(cap) if speed_m_per_s > cap => Action { gas: 0.0, ..action },
        _ => action,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_is_gas_or_brake_never_both() {
        let a = to_env_action([0.3, 0.5], 10.0, None);
        assert_eq!((a.gas, a.brake), (0.5, 0.0));
        let b = to_env_action([0.3, -0.25], 10.0, None);
        assert_eq!((b.gas, b.brake), (0.0, 0.25));
        assert_eq!(b.steer, 0.3f32 as f64);
    }

    #[test]
    fn speed_cap_cuts_gas_only_above_the_cap() {
        assert_eq!(to_env_action([0.0, 1.0], 61.0, Some(60.0)).gas, 0.0);
        assert_eq!(to_env_action([0.0, 1.0], 59.0, Some(60.0)).gas, 1.0);
        // Braking is untouched by the cap.
        assert_eq!(to_env_action([0.0, -1.0], 61.0, Some(60.0)).brake, 1.0);
    }

    #[test]
    fn normalisation_centres_the_edges_and_validates() {
        let n = Normalisation::for_features(FeatureSet::Paper);
        let mut out = [0.0; 7];
        let w = TRACK_WIDTH as f32;
        n.apply(&[0.0, 0.0, 0.0, 0.0, w, w, 100.0], &mut out);
        assert_eq!(out[4], 0.0);
        assert_eq!(out[6], 2.0);
        assert!(n.validate(FeatureSet::Paper).is_ok());
        assert!(n.validate(FeatureSet::Lookahead).is_err());
        let mut bad = n.clone();
        bad.scale[0] = f32::NAN;
        assert!(bad.validate(FeatureSet::Paper).is_err());
    }
}
