//! Rewards: gym's tile reward (docs/env.md §5, with the multi-car sharing of §8) and the paper's shaped
//! rewards f1 and f2, which are pure functions of the sensors (§9).

use core::f64::consts::PI;

use super::consts::*;
use super::sensors::{wrap_pi, Sensors};
use super::track::Track;

/// Gym's reward bookkeeping for one episode: which car has visited which tile, and each car's
/// cumulative reward. Step rewards are "cumulative − previous cumulative" exactly as gym computes
/// them, which is what makes the reset step's two tiles surface in the first real step (§5.2).
#[derive(Clone, Debug)]
pub struct TileLedger {
    num_tiles: usize,
    num_cars: usize,
    /// How many cars have visited each tile.
    visitors: Vec<u8>,
    /// `visited[car * num_tiles + tile]`.
    visited: Vec<bool>,
    visited_count: Vec<usize>,
    cumulative: Vec<f64>,
    previous: Vec<f64>,
}

impl TileLedger {
    /// An empty ledger for `num_tiles` tiles and `num_cars` cars (both ≥ 1 in practice).
    pub fn new(num_tiles: usize, num_cars: usize) -> TileLedger {
        TileLedger {
            num_tiles,
            num_cars,
            visitors: vec![0; num_tiles],
            visited: vec![false; num_tiles * num_cars],
            visited_count: vec![0; num_cars],
            cumulative: vec![0.0; num_cars],
            previous: vec![0.0; num_cars],
        }
    }

    /// Has `car` visited `tile`?
    #[inline]
    pub fn has_visited(&self, car: usize, tile: usize) -> bool {
        self.visited[car * self.num_tiles + tile]
    }

    /// A wheel of `car` began touching `tile` (§5.1). The first visit by this car pays
    /// (1 − (k−1)/N_cars)·1000/N, k counting this car among the tile's visitors (§8; for one car
    /// this is gym's 1000/N). Returns whether it paid.
    pub fn visit(&mut self, car: usize, tile: usize) -> bool {
        let slot = car * self.num_tiles + tile;
        if self.visited[slot] {
            return false;
        }
        self.visited[slot] = true;
        self.visitors[tile] = self.visitors[tile].saturating_add(1);
        let k = self.visitors[tile] as f64;
        let share = 1.0 - (k - 1.0) / self.num_cars as f64;
        self.cumulative[car] += share * (TILE_REWARD_TOTAL / self.num_tiles as f64);
        self.visited_count[car] += 1;
        true
    }

    /// Ends a real (not the reset) step for `car`: the −0.1 step penalty, then the step reward
    /// as the difference of cumulative rewards (§5.2).
    pub fn close_step(&mut self, car: usize) -> f64 {
        self.cumulative[car] -= STEP_PENALTY;
        let step = self.cumulative[car] - self.previous[car];
        self.previous[car] = self.cumulative[car];
        step
    }

    /// Tiles `car` has visited.
    pub fn visited_count(&self, car: usize) -> usize {
        self.visited_count[car]
    }

    /// Has `car` visited every tile (gym's `tile_visited_count == N`)?
    pub fn all_visited(&self, car: usize) -> bool {
        self.visited_count[car] == self.num_tiles
    }

    /// Gym's cumulative reward of `car` (the −100 replacements are not in it, as in gym).
    pub fn cumulative(&self, car: usize) -> f64 {
        self.cumulative[car]
    }
}

/// A reward weight that is NaN or infinite.
#[derive(Clone, Debug, PartialEq)]
pub struct InvalidWeight {
    /// Which weight, e.g. `f1.speed`.
    pub field: &'static str,
    /// The offending value.
    pub value: f64,
}

impl core::fmt::Display for InvalidWeight {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "reward weight `{}` is {}; every weight must be a finite number",
            self.field, self.value
        )
    }
}

impl std::error::Error for InvalidWeight {}

fn check(field: &'static str, value: f64) -> Result<(), InvalidWeight> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidWeight { field, value })
    }
}

/// Weights of the laps recipe's progress reward (ours, not the paper's). Gym pays 1000/N for each
/// of a lap's N tiles and −0.1 a tick. This pays gym's tiles (`tiles` per lap, so a tile skipped
/// by cutting a corner costs its share, as it costs the lap in gym) and, on top, `lap` per lap
/// continuously in proportion to the progress along the centre line each tick (negative when
/// driving backwards), a dense signal without the tiles' 3.5 m steps.
#[derive(Clone, Copy, Debug, PartialEq, crate::json::ToJson, crate::json::FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct ProgressWeights {
    /// Paid over one whole lap along the centre line.
    pub lap: f64,
    /// Paid over all of a lap's tiles, each on its first visit; gym's 1000.
    pub tiles: f64,
    /// Charged every tick; gym's 0.1.
    pub tick: f64,
    /// Paid (negated) on the tick the car crashes out instead of that tick's reward; gym's 100.
    pub crash: f64,
    /// Charged every tick the car is on grass (for training without grass termination, where
    /// progress across the grass would otherwise pay like progress on the road); 0 = off.
    pub grass: f64,
}

impl Default for ProgressWeights {
    fn default() -> Self {
        ProgressWeights {
            lap: TILE_REWARD_TOTAL,
            tiles: TILE_REWARD_TOTAL,
            tick: STEP_PENALTY,
            crash: -CRASH_REWARD,
            grass: 0.0,
        }
    }
}

impl ProgressWeights {
    /// An error naming a weight that is not finite.
    pub fn validate(&self) -> Result<(), InvalidWeight> {
        check("progress.lap", self.lap)?;
        check("progress.tiles", self.tiles)?;
        check("progress.tick", self.tick)?;
        check("progress.crash", self.crash)?;
        check("progress.grass", self.grass)
    }
}

/// Where the car is along the lap, as a fraction in [0, 1) of the centre line's points from the
/// start: its nearest point plus the projection onto the segment from there to the next point
/// (between −1 and 1 of a segment, so the value does not jump when the nearest point changes).
pub fn lap_position(track: &Track, s: &Sensors) -> f64 {
    let n = track.len();
    if n == 0 {
        return 0.0;
    }
    let j = s.nearest_point.min(n - 1);
    let a = track.points[j].pos();
    let seg = track.points[(j + 1) % n].pos() - a;
    let len2 = seg.length_squared();
    let t = if len2 > 0.0 {
        ((s.position - a).dot(seg) / len2).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    ((j as f64 + t) / n as f64).rem_euclid(1.0)
}

/// The progress reward of one tick that moved the car from lap position `from` to `to` (see
/// [`lap_position`]; the difference is taken the short way round) and visited `new_tiles`, a
/// share of the lap's tiles; less the grass charge when it ended `on_grass`; or −`crash` on a
/// crash.
pub fn progress_reward(
    from: f64,
    to: f64,
    new_tiles: f64,
    on_grass: bool,
    crashed: bool,
    w: &ProgressWeights,
) -> f64 {
    if crashed {
        return -w.crash;
    }
    let grass = if on_grass { w.grass } else { 0.0 };
    let mut d = to - from;
    if d > 0.5 {
        d -= 1.0;
    } else if d <= -0.5 {
        d += 1.0;
    }
    w.lap * d + w.tiles * new_tiles - w.tick - grass
}

/// Which angle f1 penalises.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, crate::json::ToJson, crate::json::FromJson,
)]
pub enum AngleTerm {
    /// The paper, read literally: the global heading `car_angle` (wrapped to (−π, π]), which
    /// rewards pointing north rather than along the road.
    #[default]
    GlobalHeading,
    /// The signed heading error to the track direction, `angle_difference`.
    AngleDifference,
}

/// Weights of the paper's first shaped reward
/// f1 = speed·v − angle·|ψ| − margin·|right − left| − grass·on_grass.
#[derive(Clone, Copy, Debug, PartialEq, crate::json::ToJson, crate::json::FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct F1Weights {
    /// Per m/s of speed (paper: 5).
    pub speed: f64,
    /// Per rad of |angle| (paper: 5).
    pub angle: f64,
    /// Per m of |distance_to_right − distance_to_left| (paper: 20).
    pub margin: f64,
    /// Paid (as a penalty) while on grass (paper: 100).
    pub grass: f64,
    /// Which angle the angle term uses.
    pub angle_term: AngleTerm,
}

impl Default for F1Weights {
    fn default() -> Self {
        F1Weights {
            speed: 5.0,
            angle: 5.0,
            margin: 20.0,
            grass: 100.0,
            angle_term: AngleTerm::GlobalHeading,
        }
    }
}

impl F1Weights {
    /// Rejects NaN or infinite weights.
    pub fn validate(&self) -> Result<(), InvalidWeight> {
        check("f1.speed", self.speed)?;
        check("f1.angle", self.angle)?;
        check("f1.margin", self.margin)?;
        check("f1.grass", self.grass)
    }
}

/// Weights of the paper's second shaped reward
/// f2 = a·(π/4 − |angle_difference|) + b·(c − |right − left|) − grass·on_grass.
#[derive(Clone, Copy, Debug, PartialEq, crate::json::ToJson, crate::json::FromJson)]
#[json(default)]
#[json(deny_unknown_fields)]
pub struct F2Weights {
    /// Heading weight a (paper: 10).
    pub a: f64,
    /// Centring weight b (paper: 10).
    pub b: f64,
    /// Centring allowance c, m (paper: 6).
    pub c: f64,
    /// Paid (as a penalty) while on grass (paper: 100).
    pub grass: f64,
}

impl Default for F2Weights {
    fn default() -> Self {
        F2Weights {
            a: 10.0,
            b: 10.0,
            c: 6.0,
            grass: 100.0,
        }
    }
}

impl F2Weights {
    /// Rejects NaN or infinite weights.
    pub fn validate(&self) -> Result<(), InvalidWeight> {
        check("f2.a", self.a)?;
        check("f2.b", self.b)?;
        check("f2.c", self.c)?;
        check("f2.grass", self.grass)
    }
}

/// The signed terms of f1 and their sum (each term is already multiplied by its weight and
/// carries its sign, so `total` = the sum of the four).
#[derive(Clone, Copy, Debug, Default, PartialEq, crate::json::ToJson, crate::json::FromJson)]
pub struct F1Terms {
    /// +speed·v.
    pub speed: f64,
    /// −angle·|ψ|.
    pub angle: f64,
    /// −margin·|right − left|.
    pub margin: f64,
    /// −grass when on grass, else 0.
    pub grass: f64,
    /// The reward.
    pub total: f64,
}

/// The signed terms of f2 and their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, crate::json::ToJson, crate::json::FromJson)]
pub struct F2Terms {
    /// a·(π/4 − |angle_difference|).
    pub heading: f64,
    /// b·(c − |right − left|).
    pub centring: f64,
    /// −grass when on grass, else 0.
    pub grass: f64,
    /// The reward.
    pub total: f64,
}

/// The paper's f1 from the post-step sensors.
pub fn f1(s: &Sensors, w: &F1Weights) -> F1Terms {
    let angle = match w.angle_term {
        AngleTerm::GlobalHeading => wrap_pi(s.car_angle),
        AngleTerm::AngleDifference => s.angle_difference,
    };
    let speed = w.speed * s.speed;
    let angle = -w.angle * angle.abs();
    let margin = -w.margin * (s.distance_to_right - s.distance_to_left).abs();
    let grass = if s.on_grass { -w.grass } else { 0.0 };
    F1Terms {
        speed,
        angle,
        margin,
        grass,
        total: speed + angle + margin + grass,
    }
}

/// The paper's f2 from the post-step sensors.
pub fn f2(s: &Sensors, w: &F2Weights) -> F2Terms {
    let heading = w.a * (PI / 4.0 - s.angle_difference.abs());
    let centring = w.b * (w.c - (s.distance_to_right - s.distance_to_left).abs());
    let grass = if s.on_grass { -w.grass } else { 0.0 };
    F2Terms {
        heading,
        centring,
        grass,
        total: heading + centring + grass,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensors() -> Sensors {
        Sensors {
            car_angle: 3.0 * PI / 2.0,
            angle_difference: -0.25,
            on_grass: false,
            driving_backward: false,
            distance_to_left: TRACK_WIDTH + 1.0,
            distance_to_right: TRACK_WIDTH - 1.0,
            speed: 20.0,
            ..Sensors::default()
        }
    }

    #[test]
    fn f1_terms_follow_the_paper() {
        let s = sensors();
        let t = f1(&s, &F1Weights::default());
        assert!((t.speed - 100.0).abs() < 1e-12);
        // 3π/2 wraps to −π/2.
        assert!((t.angle + 5.0 * PI / 2.0).abs() < 1e-12);
        assert!((t.margin + 40.0).abs() < 1e-9);
        assert_eq!(t.grass, 0.0);
        assert!((t.total - (t.speed + t.angle + t.margin)).abs() < 1e-12);
        let w = F1Weights {
            angle_term: AngleTerm::AngleDifference,
            ..F1Weights::default()
        };
        assert!((f1(&s, &w).angle + 1.25).abs() < 1e-12);
        let grass = Sensors {
            on_grass: true,
            ..s
        };
        assert_eq!(f1(&grass, &F1Weights::default()).grass, -100.0);
    }

    #[test]
    fn f2_terms_follow_the_paper() {
        let t = f2(&sensors(), &F2Weights::default());
        assert!((t.heading - 10.0 * (PI / 4.0 - 0.25)).abs() < 1e-12);
        assert!((t.centring - 10.0 * (6.0 - 2.0)).abs() < 1e-9);
        assert!((t.total - t.heading - t.centring).abs() < 1e-12);
    }

    #[test]
    fn validate_rejects_non_finite_weights() {
        assert!(F1Weights::default().validate().is_ok());
        assert!(F2Weights::default().validate().is_ok());
        let bad = F1Weights {
            margin: f64::NAN,
            ..F1Weights::default()
        };
        let err = bad.validate().unwrap_err();
        assert_eq!(err.field, "f1.margin");
        assert!(err.to_string().contains("finite"));
        let bad = F2Weights {
            c: f64::INFINITY,
            ..F2Weights::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "f2.c");
    }

    #[test]
    fn weights_round_trip_through_json_and_fill_defaults() {
        let w: F1Weights = crate::config::json::read_strict(r#"{"speed": 2.0}"#).unwrap();
        assert_eq!(w.speed, 2.0);
        assert_eq!(w.margin, 20.0);
        let json = crate::json::to_string(&F2Weights::default());
        let back: F2Weights = crate::config::json::read_strict(&json).unwrap();
        assert_eq!(back, F2Weights::default());
    }

    #[test]
    fn the_ledger_pays_each_tile_once_and_shares_between_cars() {
        let mut l = TileLedger::new(4, 2);
        assert!(l.visit(0, 1));
        assert!(!l.visit(0, 1));
        assert!(l.visit(1, 1));
        assert!((l.cumulative(0) - 250.0).abs() < 1e-12);
        assert!((l.cumulative(1) - 125.0).abs() < 1e-12);
        assert!((l.close_step(0) - 249.9).abs() < 1e-12);
        assert!((l.close_step(0) + 0.1).abs() < 1e-12);
        assert_eq!(l.visited_count(0), 1);
        assert!(!l.all_visited(0));
    }
}
