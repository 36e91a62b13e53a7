//! The car against the numbers measured on gym + Box2D (docs/env.md §4.5) and against simple physics.
//! All runs start "from rest with contacts settled": one step without an action first, as gym's
//! reset does, so the wheels' tile sets are filled before the first real step.

use ensemble_racer::env::car::Car;
use ensemble_racer::env::consts::*;
use ensemble_racer::env::Action;
use glam::DVec2;

/// A car at rest at the origin facing north after the settling step. `on_road` stands for the
/// surface under every wheel: a straight road, or grass everywhere.
fn settled(on_road: bool) -> Car {
    let mut car = Car::new(DVec2::ZERO, 0.0);
    car.step(|_, _| on_road);
    car
}

fn act(car: &mut Car, action: Action, on_road: bool) {
    car.apply_action(&action);
    car.step(|_, _| on_road);
}

const FULL_GAS: Action = Action {
    steer: 0.0,
    gas: 1.0,
    brake: 0.0,
};

/// Speeds after each of `steps` full-gas steps.
fn full_gas_speeds(on_road: bool, steps: usize) -> (Car, Vec<f64>) {
    let mut car = settled(on_road);
    let speeds = (0..steps)
        .map(|_| {
            act(&mut car, FULL_GAS, on_road);
            car.speed()
        })
        .collect();
    (car, speeds)
}

fn assert_near(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got:.4}, spec {want} ± {tol}"
    );
}

#[test]
fn full_gas_on_road_matches_the_measured_speeds_and_caps_at_100() {
    let (car, v) = full_gas_speeds(true, 300);
    assert_near("after the first step", v[0], 2.19, 0.005);
    assert_near("at 0.5 s", v[24], 23.6, 0.05);
    assert_near("at 1 s", v[49], 45.5, 0.05);
    assert_near("at 2 s", v[99], 87.6, 0.05);
    // Box2D's 2.0-per-step translation cap: exactly 100 m/s, never above, no drag.
    assert!(v.iter().all(|&s| s <= 100.0 + 1e-9));
    assert!(v[150..].iter().all(|&s| (s - 100.0).abs() < 1e-9));
    assert!(car.position().y > 200.0);
    // Straight ahead: no sideways drift, no rotation.
    assert!(car.position().x.abs() < 1e-9 && car.angle().abs() < 1e-12);
}

#[test]
fn full_gas_on_grass_matches_the_measured_speeds() {
    let (_, v) = full_gas_speeds(false, 400);
    assert_near("grass, at 1 s", v[49], 27.3, 0.05);
    assert_near("grass, at 2 s", v[99], 53.6, 0.05);
    // The cap is the same on grass (§4.5).
    assert!(v.iter().all(|&s| s <= 100.0 + 1e-9));
    assert!((v[399] - 100.0).abs() < 1e-9);
}

#[test]
fn braking_from_top_speed_stops_in_about_24_steps_over_about_22_m() {
    for brake in [0.8, 1.0] {
        let (mut car, _) = full_gas_speeds(true, 200);
        assert!((car.speed() - 100.0).abs() < 1e-9);
        let y0 = car.position().y;
        let mut steps = 0;
        while car.speed() > 0.05 && steps < 100 {
            act(
                &mut car,
                Action {
                    brake,
                    ..Action::default()
                },
                true,
            );
            steps += 1;
        }
        let distance = car.position().y - y0;
        assert!((23..=25).contains(&steps), "brake {brake}: {steps} steps");
        assert_near(&format!("brake {brake}: distance"), distance, 22.0, 1.0);
    }
}

fn steer_angles(steer: f64, steps: usize) -> Vec<f64> {
    let mut car = settled(true);
    (0..steps)
        .map(|_| {
            act(
                &mut car,
                Action {
                    steer,
                    ..Action::default()
                },
                true,
            );
            car.steer_angle()
        })
        .collect()
}

#[test]
fn full_lock_goes_0_06_to_0_36_then_0_42_and_stays() {
    for (steer, sign) in [(-1.0, 1.0), (1.0, -1.0)] {
        let a = steer_angles(steer, 100);
        for (k, angle) in a.iter().take(6).enumerate() {
            assert_near("slew", sign * angle, 0.06 * (k + 1) as f64, 1e-9);
        }
        assert_near("overshoot", sign * a[6], 0.42, 1e-9);
        assert!(a[6..].iter().all(|x| (0.40..=0.435).contains(&(sign * x))));
    }
}

#[test]
fn any_steer_of_0_43_or_more_is_full_lock() {
    for steer in [0.43, 0.5, 0.9, 1.0, 3.0, 1e6, 1e300] {
        let a = steer_angles(steer, 40);
        assert_near(&format!("steer {steer}"), a[39], -0.42, 1e-9);
        let b = steer_angles(-steer, 40);
        assert_near(&format!("steer -{steer}"), b[39], 0.42, 1e-9);
    }
    // Below it the joint settles on the target.
    assert_near("steer 0.3", steer_angles(0.3, 40)[39], -0.3, 1e-9);
}

#[test]
fn the_joint_limit_corrects_an_overshoot_to_0_4_plus_slop() {
    // Park at 0.39 (not yet at the limit), then full lock: 0.39 + 0.06 = 0.45 overshoots, and the
    // next step (limit now active) pulls it back to 0.4 + 2°.
    let mut car = settled(true);
    for _ in 0..30 {
        act(
            &mut car,
            Action {
                steer: -0.39,
                ..Action::default()
            },
            true,
        );
    }
    assert_near("parked", car.steer_angle(), 0.39, 1e-9);
    let mut angles = Vec::new();
    for _ in 0..20 {
        act(
            &mut car,
            Action {
                steer: -1.0,
                ..Action::default()
            },
            true,
        );
        angles.push(car.steer_angle());
    }
    assert_near("overshoot", angles[0], 0.45, 1e-9);
    assert_near("corrected", angles[1], STEER_LIMIT + ANGULAR_SLOP, 1e-12);
    assert!(angles[1..].iter().all(|a| (0.40..=0.435).contains(a)));
    // Releasing the wheel lets it come back at the slew rate.
    act(&mut car, Action::default(), true);
    assert_near(
        "release",
        car.steer_angle(),
        STEER_LIMIT + ANGULAR_SLOP - 0.06,
        1e-9,
    );
}

/// Heading rate and speed per step while coasting with a fixed steer, after reaching `speed`.
fn coast_and_steer(speed: f64, steer: f64, steps: usize, on_road: bool) -> (Car, Vec<DVec2>) {
    let mut car = settled(on_road);
    while car.speed() < speed {
        act(&mut car, FULL_GAS, on_road);
    }
    let mut velocities = Vec::new();
    for _ in 0..steps {
        act(
            &mut car,
            Action {
                steer,
                ..Action::default()
            },
            on_road,
        );
        velocities.push(car.velocity());
    }
    (car, velocities)
}

#[test]
fn gentle_steady_turn_follows_the_kinematic_bicycle() {
    let wheelbase = WHEEL_POS[0][1] - WHEEL_POS[2][1];
    let mut car = settled(true);
    while car.speed() < 10.0 {
        act(&mut car, FULL_GAS, true);
    }
    // Coast until the spinning rear wheels have given back their spin (they push on after the
    // gas is cut: the full-gas start is traction-limited, §4.5).
    for _ in 0..100 {
        act(&mut car, Action::default(), true);
    }
    let v0 = car.speed();
    let mut rates = Vec::new();
    for _ in 0..150 {
        act(
            &mut car,
            Action {
                steer: 0.3,
                ..Action::default()
            },
            true,
        );
        rates.push((car.angular_velocity(), car.speed()));
    }
    let delta = car.steer_angle();
    assert_near("steer angle", delta, -0.3, 1e-9);
    // Steer +0.3 is a right turn: clockwise, negative yaw rate.
    let (rate, speed) = rates[149];
    let kinematic = speed * libm::tan(delta) / wheelbase;
    let ratio = rate / kinematic;
    assert!(
        (0.6..1.4).contains(&ratio),
        "yaw rate {rate:.3} vs v·tanδ/L {kinematic:.3} (v {speed:.2})"
    );
    // Steady: the path curvature (yaw rate / speed) hardly moves over the last second.
    let curvatures: Vec<f64> = rates[100..].iter().map(|(w, v)| w / v).collect();
    let (lo, hi) = curvatures
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), c| {
            (l.min(*c), h.max(*c))
        });
    assert!((hi - lo).abs() < 0.05 * lo.abs(), "curvature {lo}..{hi}");
    // Coasting through a turn bleeds speed slowly, never gains it.
    assert!(speed <= v0 && speed > 0.8 * v0, "speed {speed} from {v0}");
}

/// Largest lateral acceleration (perpendicular to the velocity) over a run, m/s².
fn peak_lateral_acceleration(velocities: &[DVec2]) -> f64 {
    velocities
        .windows(2)
        .map(|w| {
            let accel = (w[1] - w[0]) / DT;
            let dir = w[1].normalize_or_zero();
            accel.perp_dot(dir).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn grass_grip_lowers_the_cornering_force() {
    let (_, road) = coast_and_steer(25.0, 1.0, 100, true);
    let (_, grass) = coast_and_steer(25.0, 1.0, 100, false);
    let road_peak = peak_lateral_acceleration(&road);
    let grass_peak = peak_lateral_acceleration(&grass);
    // Four friction circles of 400 (road) or 240 (grass) bound the total force.
    assert!(
        road_peak <= 4.0 * FRICTION_LIMIT / CAR_MASS + 1e-6,
        "{road_peak}"
    );
    assert!(
        grass_peak <= 4.0 * FRICTION_LIMIT * GRASS_FRICTION_FACTOR / CAR_MASS + 1e-6,
        "{grass_peak}"
    );
    assert!(
        grass_peak < 0.85 * road_peak,
        "grass {grass_peak:.1} vs road {road_peak:.1} m/s²"
    );
    // Less grip, wider turn: after one second at full lock the car has turned less on grass.
    let turned = |v: &[DVec2]| v[0].angle_to(v[49]).abs();
    assert!(
        turned(&grass) < 0.85 * turned(&road),
        "turned {:.3} rad on grass vs {:.3} on road",
        turned(&grass),
        turned(&road)
    );
}

#[test]
fn a_full_lock_drift_stays_finite_and_capped() {
    let (car, v) = coast_and_steer(60.0, -1.0, 500, true);
    assert!(v
        .iter()
        .all(|v| v.is_finite() && v.length() <= 100.0 + 1e-9));
    assert!(car.angular_velocity().abs() * DT <= MAX_ROTATION + 1e-12);
    // Full lock to the left turns the car CCW.
    assert!(car.angle() > 1.0);
}
