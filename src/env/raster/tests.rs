use std::collections::BTreeSet;

use super::*;
use crate::env::track::TrackPoint;

const FIELD: [u8; 3] = [102, 204, 102];
const GRASS: [u8; 3] = [102, 230, 102];
const HULL: [u8; 3] = [204, 0, 0];
const ROAD_GREYS: [[u8; 3]; 3] = [[102, 102, 102], [105, 105, 105], [107, 107, 107]];
const KERBS: [[u8; 3]; 2] = [[255, 255, 255], [255, 0, 0]];
/// The measured v0 colour set of §6.2.
const MEASURED: [[u8; 3]; 7] = [
    FIELD,
    GRASS,
    ROAD_GREYS[0],
    ROAD_GREYS[1],
    ROAD_GREYS[2],
    HULL,
    [0, 0, 0],
];

/// A car at rest with everything zero, facing `angle`.
fn parked(position: DVec2, angle: f64) -> RenderCar {
    RenderCar {
        position,
        angle,
        velocity: DVec2::ZERO,
        angular_velocity: 0.0,
        steer_angle: 0.0,
        wheel_omega: [0.0; 4],
        wheel_phase: [0.0; 4],
        color: HULL,
    }
}

/// A counter-clockwise circular track of radius `r` m (locally almost straight).
fn circle(r: f64) -> Track {
    let n = (2.0 * core::f64::consts::PI * r / TRACK_DETAIL_STEP) as usize;
    let points = (0..n)
        .map(|i| {
            let a = 2.0 * core::f64::consts::PI * i as f64 / n as f64;
            TrackPoint {
                alpha: a,
                beta: a,
                x: r * libm::cos(a),
                y: r * libm::sin(a),
            }
        })
        .collect();
    Track::from_points(0, points, 1)
}

fn render(track: &Track, cars: &[RenderCar], t: f64) -> Vec<u8> {
    let mut out = vec![7u8; FRAME_LEN];
    render_state(track, &[], cars, 0, t, &mut out).unwrap();
    out
}

fn px(frame: &[u8], col: usize, row: usize) -> [u8; 3] {
    let i = (row * STATE_W + col) * 3;
    [frame[i], frame[i + 1], frame[i + 2]]
}

fn colours(frame: &[u8], rows: core::ops::Range<usize>) -> BTreeSet<[u8; 3]> {
    rows.flat_map(|r| (0..STATE_W).map(move |c| (c, r)))
        .map(|(c, r)| px(frame, c, r))
        .collect()
}

fn is_road(c: [u8; 3]) -> bool {
    ROAD_GREYS.contains(&c)
}

#[test]
fn a_settled_frame_on_the_road_has_exactly_the_measured_colours() {
    let mut exact = 0;
    for seed in 0..20 {
        let track = Track::generate(seed);
        let (pos, beta) = track.start();
        let frame = render(&track, &[parked(pos, beta)], 1.0);
        let set = colours(&frame, 0..STATE_H);
        let extra: Vec<_> = set
            .iter()
            .filter(|c| !MEASURED.contains(c) && !KERBS.contains(c))
            .collect();
        assert!(extra.is_empty(), "seed {seed}: unexpected {extra:?}");
        for needed in [ROAD_GREYS[0], ROAD_GREYS[1], ROAD_GREYS[2], HULL, [0, 0, 0]] {
            assert!(set.contains(&needed), "seed {seed}: no {needed:?}");
        }
        if set == MEASURED.into_iter().collect() {
            exact += 1;
        }
    }
    assert!(
        exact >= 3,
        "only {exact} seeds gave exactly the measured set"
    );
}

#[test]
fn kerbs_in_view_show_their_colours() {
    let track = Track::generate(3);
    let kerb = track.kerbs[track.kerbs.len() / 2];
    let frame = render(&track, &[parked(kerb.quad[0], 0.0)], 1.0);
    let set = colours(&frame, 0..SCENE_H);
    assert!(
        set.contains(&KERBS[0]) && set.contains(&KERBS[1]),
        "{set:?}"
    );
}

#[test]
fn the_hull_is_centred_near_col_48_row_72() {
    let track = circle(150.0);
    for angle in [0.0, 0.7, 2.0, -2.8] {
        let frame = render(&track, &[parked(DVec2::new(150.0, 0.0), angle)], 1.0);
        let (mut n, mut sc, mut sr) = (0.0, 0.0, 0.0);
        for r in 0..STATE_H {
            for c in 0..STATE_W {
                if px(&frame, c, r) == HULL {
                    n += 1.0;
                    sc += c as f64 + 0.5;
                    sr += r as f64 + 0.5;
                }
            }
        }
        // The hull spans y −2.4..2.6 m ≈ 10 rows and x ±1.2 m ≈ 4 columns.
        // 7.06 m² of hull at 1.555 × 1.944 px/m is about 21 pixels.
        assert!((12.0..40.0).contains(&n), "{n} hull pixels");
        let (mc, mr) = (sc / n, sr / n);
        assert!((mc - 48.0).abs() < 1.0, "angle {angle}: column {mc}");
        assert!((mr - 72.0).abs() < 1.5, "angle {angle}: row {mr}");
    }
}

#[test]
fn the_hud_is_rows_84_to_95_black_except_for_the_bars() {
    let track = circle(150.0);
    let still = render(&track, &[parked(DVec2::new(150.0, 0.0), 0.0)], 1.0);
    assert_eq!(colours(&still, SCENE_H..STATE_H), [[0, 0, 0]].into());
    assert_ne!(colours(&still, SCENE_H - 1..SCENE_H), [[0, 0, 0]].into());

    let mut car = parked(DVec2::new(150.0, 0.0), 0.0);
    car.velocity = DVec2::new(0.0, 20.0); // speed bar 0.4 → 0.96 px from row 93.6 up
    car.wheel_omega = [50.0, 50.0, 50.0, 50.0]; // 0.5 → rows 92 and 93
    car.steer_angle = 0.3; // −3 → columns 40.8..48
    car.angular_velocity = 1.0; // −0.8 → columns 70.08..72
    let frame = render(&track, &[car], 1.0);
    let white = [255, 255, 255];
    let (blue, purple, green, red) = ([0, 0, 255], [51, 0, 255], [0, 255, 0], [255, 0, 0]);
    assert_eq!(
        colours(&frame, SCENE_H..STATE_H),
        [[0, 0, 0], white, blue, purple, green, red].into()
    );
    for r in [84, 85, 91, 94, 95] {
        assert_eq!(colours(&frame, r..r + 1), [[0, 0, 0]].into(), "row {r}");
    }
    assert_eq!(px(&frame, 12, 93), white);
    assert_eq!(px(&frame, 13, 93), white);
    assert_eq!(px(&frame, 14, 93), [0, 0, 0]);
    assert_eq!(px(&frame, 12, 92), [0, 0, 0]);
    assert_eq!(px(&frame, 17, 92), blue);
    assert_eq!(px(&frame, 22, 93), purple);
    for c in 41..48 {
        assert_eq!(px(&frame, c, 88), green, "column {c}");
    }
    assert_eq!(px(&frame, 40, 88), [0, 0, 0]);
    assert_eq!(px(&frame, 48, 88), [0, 0, 0]);
    assert_eq!(px(&frame, 70, 86), red);
    assert_eq!(px(&frame, 71, 90), red);
    assert_eq!(px(&frame, 72, 88), [0, 0, 0]);
}

#[test]
fn the_first_frame_shows_the_whole_track() {
    let track = Track::generate(4);
    let (pos, beta) = track.start();
    let frame = render(&track, &[parked(pos, beta)], 0.02);
    let (mut c_lo, mut c_hi, mut r_lo, mut r_hi) = (STATE_W, 0, STATE_H, 0);
    for r in 0..SCENE_H {
        for c in 0..STATE_W {
            if is_road(px(&frame, c, r)) {
                (c_lo, c_hi, r_lo, r_hi) = (c_lo.min(c), c_hi.max(c), r_lo.min(r), r_hi.max(r));
            }
        }
    }
    // At 0.0876 × 0.109 px/m a ~300 m wide loop is ~26 × 33 px; the car sits on its east side.
    assert!(c_hi - c_lo >= 18, "road columns {c_lo}..{c_hi}");
    assert!(r_hi - r_lo >= 18, "road rows {r_lo}..{r_hi}");
    assert!(c_lo < 40 && c_hi >= 48, "road columns {c_lo}..{c_hi}");
    // Every tile centre maps into the frame.
    let view = camera(&parked(pos, beta), 0.02).unwrap();
    for tile in &track.tiles {
        let p = view.apply((tile[0] + tile[1] + tile[2] + tile[3]) / 4.0);
        assert!(p.x > 0.0 && p.x < 96.0 && p.y > 0.0 && p.y < 96.0, "{p}");
    }
    // The black world outside the field is visible too.
    assert!(colours(&frame, 0..SCENE_H).contains(&[0, 0, 0]));
}

#[test]
fn turning_the_car_at_rest_turns_the_view() {
    let track = circle(150.0);
    let at = DVec2::new(150.0, 0.0);
    // β = 0 at (150, 0): the road runs north, so it is straight ahead of a north-facing car.
    let ahead = |f: &[u8]| (20..60).all(|r| is_road(px(f, 48, r)));
    let right = |f: &[u8]| (56..90).all(|c| is_road(px(f, c, 72)));
    let along = render(&track, &[parked(at, 0.0)], 1.0);
    assert!(ahead(&along) && !right(&along));
    // Turned left by π/2 the car faces west; the road now runs to its right.
    let across = render(&track, &[parked(at, core::f64::consts::FRAC_PI_2)], 1.0);
    assert!(right(&across) && !ahead(&across));
    // Moving, the camera follows the velocity rather than the nose (v0 / MCR).
    let mut sliding = parked(at, core::f64::consts::FRAC_PI_2);
    sliding.velocity = DVec2::new(0.0, 10.0);
    let follows = render(&track, &[sliding], 1.0);
    assert!(ahead(&follows));
}

#[test]
fn every_car_is_drawn_in_every_view() {
    let track = circle(150.0);
    let mut other = parked(DVec2::new(150.0, 5.0), 0.0);
    other.color = [0, 0, 204];
    let me = parked(DVec2::new(150.0, 0.0), 0.0);
    let mut out = vec![0u8; FRAME_LEN];
    // 5 m at 1.944 px/m is 9.7 rows: the other car ahead at row 62, or me behind at row 82.
    render_state(&track, &[], &[me, other], 0, 1.0, &mut out).unwrap();
    assert_eq!(px(&out, 48, 72), HULL);
    assert_eq!(px(&out, 48, 62), [0, 0, 204]);
    render_state(&track, &[], &[me, other], 1, 1.0, &mut out).unwrap();
    assert_eq!(px(&out, 48, 72), [0, 0, 204]);
    assert_eq!(px(&out, 48, 81), HULL);
}

#[test]
fn touched_tiles_turn_base_grey() {
    let track = circle(150.0);
    let touched = vec![true; track.len()];
    let mut out = vec![0u8; FRAME_LEN];
    let car = parked(DVec2::new(150.0, 0.0), 0.0);
    render_state(&track, &touched, &[car], 0, 1.0, &mut out).unwrap();
    let set = colours(&out, 0..SCENE_H);
    assert!(set.contains(&ROAD_GREYS[0]));
    assert!(!set.contains(&ROAD_GREYS[1]) && !set.contains(&ROAD_GREYS[2]));
}

#[test]
fn the_tread_patch_turns_with_the_phase() {
    assert!(tread_patch(0.0).is_some_and(|p| p[0].y == p[2].y)); // zero height
    assert!(tread_patch(1.0).is_none()); // both ends on the hidden half
                                         // Centred on the visible half: the band spans ±0.565·WHEEL_R.
    let phase = -core::f64::consts::FRAC_PI_2 - 0.6;
    let p = tread_patch(phase).unwrap();
    assert!((p[2].y - p[0].y - 2.0 * 0.565 * WHEEL_R).abs() < 1e-3);
    // About one pixel per wheel: some of a few sub-pixel placements must show it.
    let track = circle(150.0);
    let grey = (0..8).any(|k| {
        let mut car = parked(DVec2::new(150.0 + 0.1 * k as f64, 0.13 * k as f64), 0.0);
        car.wheel_phase = [phase; 4];
        colours(&render(&track, &[car], 1.0), 0..SCENE_H).contains(&[77, 77, 77])
    });
    assert!(grey);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let track = circle(150.0);
    let car = parked(DVec2::new(150.0, 0.0), 0.0);
    let mut short = vec![0u8; FRAME_LEN - 1];
    assert!(render_state(&track, &[], &[car], 0, 1.0, &mut short).is_err());
    let mut out = vec![9u8; FRAME_LEN];
    assert!(render_state(&track, &[], &[car], 1, 1.0, &mut out).is_err());
    assert!(render_state(&track, &[], &[], 0, 1.0, &mut out).is_err());
    assert!(render_state(&track, &[], &[car], 0, f64::NAN, &mut out).is_err());

    let mut lost = car;
    lost.position = DVec2::new(f64::NAN, 0.0);
    assert!(render_state(&track, &[], &[lost], 0, 1.0, &mut out).is_err());
    assert!(
        out.iter().all(|&b| b == 0),
        "a failed render leaves a black frame"
    );
    // Another car's NaN only hides that car; NaN bars are left out.
    let mut odd = car;
    odd.wheel_omega = [f64::NAN, f64::INFINITY, 1e308, -1e308];
    odd.angular_velocity = f64::NAN;
    render_state(&track, &[], &[odd, lost], 0, 1.0, &mut out).unwrap();
    // Far away, huge and negative times do not panic either.
    let far = parked(DVec2::new(1e12, -1e12), 1e9);
    render_state(&track, &[], &[far], 0, 1e12, &mut out).unwrap();
    render_state(&track, &[], &[car], 0, -5.0, &mut out).unwrap();

    let mut scene = vec![0u8; SCENE_H * STATE_W * 3];
    assert!(crop_scene(&out[1..], &mut scene).is_err());
    assert!(crop_scene(&out, &mut scene[1..]).is_err());
}

#[test]
fn crop_keeps_the_scene_rows() {
    let track = circle(150.0);
    let frame = render(&track, &[parked(DVec2::new(150.0, 0.0), 0.0)], 1.0);
    let mut scene = vec![0u8; SCENE_H * STATE_W * 3];
    crop_scene(&frame, &mut scene).unwrap();
    assert_eq!(&scene[..], &frame[..scene.len()]);
}

#[test]
fn the_same_inputs_give_the_same_bytes() {
    let track = Track::generate(8);
    let (pos, beta) = track.start();
    let mut car = parked(pos, beta);
    car.velocity = DVec2::new(3.0, 7.0);
    car.wheel_phase = [0.3, 2.0, 4.0, 5.5];
    assert_eq!(render(&track, &[car], 0.5), render(&track, &[car], 0.5));
}

/// FNV-1a of the bytes, to pin a frame across targets.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The same frame natively and in wasm. The hash was also produced by a wasm32 build run in
/// node (a throwaway cdylib calling `render_state`); the crate's own wasm test build waits on
/// proptest's getrandom, which needs its `wasm_js` feature.
#[cfg_attr(not(target_arch = "wasm32"), test)]
#[cfg_attr(target_arch = "wasm32", wasm_bindgen_test::wasm_bindgen_test)]
fn a_pinned_frame_has_the_same_bytes_on_every_target() {
    let track = Track::generate(8);
    let (pos, beta) = track.start();
    let mut car = parked(pos + DVec2::new(0.3, -0.7), beta + 0.2);
    car.velocity = DVec2::new(3.0, 7.0);
    car.angular_velocity = -0.4;
    car.steer_angle = -0.25;
    car.wheel_omega = [40.0, 41.0, 45.0, 46.0];
    car.wheel_phase = [0.3, 2.0, 4.0, 5.5];
    let mut touched = vec![false; track.len()];
    touched[..5].fill(true);
    let mut out = vec![0u8; FRAME_LEN];
    render_state(&track, &touched, &[car], 0, 0.5, &mut out).unwrap();
    assert_eq!(fnv1a(&out), 9_075_877_403_996_799_272);
}
