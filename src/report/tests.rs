//! Whole-chart tests. Set `REPORT_SAMPLES_DIR` to also write the sample charts there as PNGs,
//! to look at them: `REPORT_SAMPLES_DIR=/tmp cargo test --lib report::`.

use super::*;

const WHITE: Rgb = [255, 255, 255];
const CRIMSON: Rgb = [200, 20, 60];

/// Deterministic noise in [-1, 1] for sample data (xorshift), so the samples need no RNG crate.
fn noise(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// Pixels within a small distance of `color` (anti-aliased edges of thin lines are blends).
fn count(canvas: &Canvas, color: Rgb) -> usize {
    let near = |p: &[u8]| p.iter().zip(color).all(|(a, b)| a.abs_diff(b) <= 40);
    canvas.pixels().chunks(3).filter(|p| near(p)).count()
}

fn is(canvas: &Canvas, x: u32, y: u32, color: Rgb) -> bool {
    canvas
        .pixel(x, y)
        .is_some_and(|p| p.iter().zip(color).all(|(a, b)| a.abs_diff(b) <= 40))
}

fn save_sample(name: &str, canvas: &Canvas) {
    if let Some(dir) = std::env::var_os("REPORT_SAMPLES_DIR") {
        let path = std::path::Path::new(&dir).join(name);
        assert_eq!(canvas.save_png(&path), Ok(()));
    }
}

/// Three noisy learning curves shaped like Fig. 8–10, the last with a ±std band.
fn learning_curves() -> LineChart {
    let mut state = 0x9E37_79B9_7F4A_7C15;
    let mut chart = LineChart::new("Reward vs. episode (sample data)", "episode", "reward");
    for (i, (name, top, rate)) in [
        ("Sensor net baseline", 40_000.0, 0.012),
        ("Bootstrapping", 45_000.0, 0.010),
        ("Ensemble + bootstrapping", 77_000.0, 0.006),
    ]
    .into_iter()
    .enumerate()
    {
        let points: Vec<(f64, f64)> = (0..600)
            .map(|e| {
                let mean =
                    top / (1.0 + (-(e as f64 - 250.0 + 60.0 * i as f64) * rate).exp()) - 2_000.0;
                (
                    e as f64,
                    mean + noise(&mut state) * top * 0.25 / (1.0 + i as f64),
                )
            })
            .collect();
        let mut series = Series::new(name, points, PALETTE[i]).with_moving_average(25);
        if i == 2 {
            let band = series
                .points
                .iter()
                .map(|&(x, y)| (x, y - 6_000.0 - x * 5.0, y + 6_000.0 + x * 5.0))
                .collect();
            series = series.with_band(moving_band(band));
        }
        chart.series.push(series);
    }
    chart
}

/// Smooths a sample band so it looks like a mean ± std over seeds.
fn moving_band(band: Vec<(f64, f64, f64)>) -> Vec<(f64, f64, f64)> {
    let lo = moving_average(&band.iter().map(|b| b.1).collect::<Vec<_>>(), 25);
    let hi = moving_average(&band.iter().map(|b| b.2).collect::<Vec<_>>(), 25);
    band.iter()
        .zip(lo.iter().zip(hi))
        .map(|(b, (l, h))| (b.0, *l, h))
        .collect()
}

/// The three Fig. 4 panels, with a few empty bins.
fn state_action_panels() -> Vec<BinChart> {
    let bins = |lo: f64, hi: f64, f: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (0..20)
            .map(|i| {
                let x = lo + (hi - lo) * (i as f64 + 0.5) / 20.0;
                (
                    x,
                    if i % 7 == 6 {
                        f64::NAN
                    } else {
                        f(x).clamp(-1.0, 1.0)
                    },
                )
            })
            .collect()
    };
    let mut speed = BinChart::new("speed vs. gas / brake", "speed (km/h)", "mean action");
    speed.series.push(Series::new(
        "gas",
        bins(0.0, 100.0, &|v| if v < 60.0 { 0.9 } else { 0.1 }),
        PALETTE[2],
    ));
    speed.series.push(Series::new(
        "brake",
        bins(0.0, 100.0, &|v| 0.05 + v * 0.001),
        PALETTE[3],
    ));
    let mut angle = BinChart::new("angle vs. steer", "angle to road (rad)", "mean steer");
    angle.series.push(Series::new(
        "steer",
        bins(-1.0, 1.0, &|a| -0.9 * a),
        PALETTE[0],
    ));
    let mut margin = BinChart::new("margin vs. steer", "margin (m)", "mean steer");
    margin.series.push(Series::new(
        "steer",
        bins(-5.0, 5.0, &|m| 0.08 * m),
        PALETTE[0],
    ));
    vec![speed, angle, margin]
}

/// Mean row of the pixels of `color` in columns `x0..x1` (smaller = higher on the picture);
/// `None` when there are none.
fn mean_row(canvas: &Canvas, color: Rgb, x0: u32, x1: u32) -> Option<f64> {
    let (mut sum, mut n) = (0.0, 0usize);
    for x in x0..x1 {
        for y in 0..canvas.height() {
            if is(canvas, x, y, color) {
                sum += f64::from(y);
                n += 1;
            }
        }
    }
    (n > 0).then(|| sum / n as f64)
}

#[test]
fn learning_curve_sample_renders() {
    let canvas = learning_curves().render(900, 500);
    assert_eq!((canvas.width(), canvas.height()), (900, 500));
    // Every series is drawn, and each rises (its curves are logistic): its pixels in the right
    // third sit higher than those in the left third.
    for color in &PALETTE[..3] {
        assert!(count(&canvas, *color) > 300, "{color:?}");
        let left = mean_row(&canvas, *color, 80, 300).expect("drawn on the left");
        let right = mean_row(&canvas, *color, 600, 880).expect("drawn on the right");
        assert!(
            right + 40.0 < left,
            "{color:?}: left row {left}, right row {right}"
        );
    }
    save_sample("report_learning_curves.png", &canvas);
}

#[test]
fn bin_chart_sample_renders() {
    let panels: Vec<Canvas> = state_action_panels()
        .iter()
        .map(|p| p.render(420, 380))
        .collect();
    let canvas = hstack(&panels);
    assert_eq!((canvas.width(), canvas.height()), (1260, 380));
    // The speed panel's gas is high below 60 km/h and low above; the angle panel's steer falls
    // from +0.9 to −0.9 across it; the margin panel's steer rises.
    let (speed, angle, margin) = (0, 420, 840);
    let gas_left = mean_row(&canvas, PALETTE[2], speed + 60, speed + 200).expect("gas drawn");
    let gas_right = mean_row(&canvas, PALETTE[2], speed + 320, speed + 410).expect("gas drawn");
    assert!(
        gas_left + 60.0 < gas_right,
        "gas {gas_left} then {gas_right}"
    );
    let steer = |x0: u32, x1: u32| mean_row(&canvas, PALETTE[0], x0, x1).expect("steer drawn");
    assert!(steer(angle + 60, angle + 160) + 60.0 < steer(angle + 300, angle + 410));
    assert!(steer(margin + 300, margin + 410) + 20.0 < steer(margin + 60, margin + 160));
    save_sample("report_state_action.png", &canvas);
}

#[test]
fn font_specimen_renders() {
    let lines = [
        " !\"#$%&'()*+,-./0123456789:;<=>?@",
        "ABCDEFGHIJKLMNOPQRSTUVWXYZ[\\]^_`",
        "abcdefghijklmnopqrstuvwxyz{|}~ ·±−×°σ",
    ];
    let mut canvas = Canvas::new(700, 110, WHITE);
    for (i, line) in lines.iter().enumerate() {
        canvas.text(10, 10 + 32 * i as i64, line, 3, [0, 0, 0]);
        assert!(text_width(line, 3) < 690);
    }
    save_sample("report_font.png", &canvas);
}

#[test]
fn series_colour_is_drawn_and_background_is_elsewhere() {
    let mut chart = LineChart::new("", "", "");
    chart
        .series
        .push(Series::new("", vec![(0.0, 0.5), (10.0, 0.5)], CRIMSON));
    chart.y_range = Some((0.0, 1.0));
    let canvas = chart.render(300, 200);
    assert!(count(&canvas, CRIMSON) > 200);
    // Every row holding the colour is one line's worth, in the middle of the plot.
    let rows: Vec<u32> = (0..200)
        .filter(|&y| (0..300).any(|x| is(&canvas, x, y, CRIMSON)))
        .collect();
    assert!(rows.len() <= 3, "{rows:?}");
    for (x, y) in [(0, 0), (299, 0), (299, 199), (150, 20), (150, 150)] {
        assert_eq!(canvas.pixel(x, y), Some(WHITE), "({x}, {y})");
    }
}

#[test]
fn bin_chart_skips_empty_bins_and_draws_a_zero_line() {
    let mut chart = BinChart::new("t", "x", "y");
    chart.series.push(Series::new(
        "a",
        vec![(0.0, 0.5), (1.0, f64::NAN), (2.0, -0.5)],
        CRIMSON,
    ));
    let canvas = chart.render(300, 200);
    assert!(count(&canvas, CRIMSON) > 50);
    // The zero line is drawn in its own grey, which nothing else uses.
    assert!(count(&canvas, [120, 120, 120]) > 50);
}

#[test]
fn degenerate_data_renders_without_panic() {
    let cases: Vec<Vec<(f64, f64)>> = vec![
        vec![],
        vec![(f64::NAN, f64::NAN); 5],
        vec![(3.0, 7.0)],
        vec![(0.0, 2.0), (1.0, 2.0), (2.0, 2.0)],
        vec![
            (0.0, f64::INFINITY),
            (1.0, 1e308),
            (2.0, -1e308),
            (f64::NEG_INFINITY, 0.0),
        ],
        vec![(5.0, 1.0), (5.0, 2.0)],
    ];
    for points in cases {
        let series = Series::new("s", points.clone(), CRIMSON)
            .with_moving_average(0)
            .with_band(points.iter().map(|p| (p.0, p.1 - 1.0, f64::NAN)).collect());
        let mut line = LineChart::new("title", "x", "y");
        line.series.push(series.clone());
        let mut bins = BinChart::new("title", "x", "y");
        bins.series.push(series);
        bins.y_range = (1.0, 1.0);
        for (w, h) in [(900, 500), (1, 1), (40, 30)] {
            assert_eq!(line.render(w, h).width(), w);
            assert_eq!(bins.render(w, h).height(), h);
        }
    }
    assert_eq!(LineChart::default().render(10, 10).width(), 10);
}

#[test]
fn a_single_point_is_visible() {
    let mut chart = LineChart::new("", "", "");
    chart
        .series
        .push(Series::new("", vec![(3.0, 7.0)], CRIMSON));
    assert!(count(&chart.render(200, 150), CRIMSON) > 0);
}

#[test]
fn moving_average_trails_and_skips_non_finite() {
    assert_eq!(
        moving_average(&[1.0, 2.0, 3.0, 4.0], 2),
        [1.0, 1.5, 2.5, 3.5]
    );
    assert_eq!(moving_average(&[1.0, 2.0], 0), [1.0, 2.0]);
    let m = moving_average(&[f64::NAN, 2.0, f64::INFINITY, 4.0], 2);
    assert!(m[0].is_nan());
    assert_eq!(&m[1..], &[2.0, 2.0, 4.0]);
    assert!(moving_average(&[], 3).is_empty());
}

#[test]
fn chart_png_decodes_to_the_same_size() {
    let bytes = learning_curves().render(640, 360).to_png().expect("encode");
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
    let reader = png::Decoder::new(bytes.as_slice())
        .read_info()
        .expect("decode");
    assert_eq!((reader.info().width, reader.info().height), (640, 360));
}
