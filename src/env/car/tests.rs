use super::*;

fn settled(on_road: bool) -> Car {
    let mut car = Car::new(DVec2::ZERO, 0.0);
    car.step(|_, _| on_road);
    car
}

fn drive(car: &mut Car, action: Action, steps: usize, on_road: bool) {
    for _ in 0..steps {
        car.apply_action(&action);
        car.step(|_, _| on_road);
    }
}

#[test]
fn the_first_full_gas_step_is_traction_limited() {
    let mut car = settled(true);
    drive(
        &mut car,
        Action {
            gas: 1.0,
            ..Action::default()
        },
        1,
        true,
    );
    // 2 rear wheels × 400 N / 7.3019 kg × 0.02 s (§4.5).
    assert!((car.speed() - 2.0 * 400.0 / CAR_MASS * DT).abs() < 1e-12);
    assert!((car.speed() - 2.19).abs() < 0.005);
}

#[test]
fn gas_ramps_up_by_a_tenth_and_drops_at_once() {
    let mut car = Car::new(DVec2::ZERO, 0.0);
    for k in 1..=12 {
        car.apply_action(&Action {
            gas: 5.0,
            ..Action::default()
        });
        assert!((car.gas() - (0.1 * k as f64).min(1.0)).abs() < 1e-12);
    }
    car.apply_action(&Action {
        gas: 0.3,
        ..Action::default()
    });
    // gym adds the (negative) difference, so 1.0 + (0.3 − 1.0) is not exactly 0.3.
    assert!((car.gas() - 0.3).abs() < 1e-15);
    car.apply_action(&Action {
        gas: -2.0,
        ..Action::default()
    });
    assert_eq!(car.gas(), 0.0);
}

#[test]
fn full_lock_slews_then_overshoots_to_0_42() {
    let mut car = settled(true);
    let mut angles = Vec::new();
    for _ in 0..12 {
        car.apply_action(&Action {
            steer: -1.0,
            ..Action::default()
        });
        car.step(|_, _| true);
        angles.push(car.steer_angle());
    }
    for (k, a) in angles.iter().take(6).enumerate() {
        assert!((a - 0.06 * (k + 1) as f64).abs() < 1e-9, "{angles:?}");
    }
    for a in &angles[6..] {
        assert!((a - 0.42).abs() < 1e-9, "{angles:?}");
    }
}

#[test]
fn the_collision_outline_is_convex_and_covers_every_part() {
    let outline = Car::new(DVec2::ZERO, 0.0).collision_outline();
    let n = outline.len();
    for i in 0..n {
        let (a, b, c) = (outline[i], outline[(i + 1) % n], outline[(i + 2) % n]);
        assert!(
            (b - a).perp_dot(c - b) < 0.0,
            "not convex (clockwise) at {i}"
        );
    }
    let mut parts: Vec<DVec2> = [&HULL_POLY1[..], &HULL_POLY2, &HULL_POLY3, &HULL_POLY4]
        .iter()
        .flat_map(|p| p.iter().map(|q| DVec2::new(q[0], q[1]) * SIZE))
        .collect();
    for i in 0..4 {
        parts.extend(geom::oriented_box(
            wheel_local(i),
            0.0,
            1.0,
            WHEEL_W,
            WHEEL_R,
        ));
    }
    for p in parts {
        for i in 0..n {
            let (a, b) = (outline[i], outline[(i + 1) % n]);
            assert!((b - a).perp_dot(p - a) <= 1e-12, "{p} outside edge {i}");
        }
    }
    assert!(outline.iter().all(|p| p.length() < CAR_BOUND_RADIUS));
}

#[test]
fn hull_origin_and_com_are_consistent() {
    let car = Car::new(DVec2::new(10.0, -3.0), 1.0);
    assert!((car.position() - DVec2::new(10.0, -3.0)).length() < 1e-12);
    assert!((car.com() - car.position()).length() - 0.08046 < 1e-12);
    let wheels = car.wheel_positions();
    // Front wheels ahead of the rear ones along f(θ).
    let fwd = DVec2::new(-libm::sin(1.0), libm::cos(1.0));
    assert!((wheels[0] - wheels[2]).dot(fwd) > 3.2);
}
