//! The car's shape for drawing, from the environment's constants.

use wasm_bindgen::prelude::*;

/// What the page needs to draw a car, all from `env::consts` so that no dimension is repeated in
/// JavaScript: hull polygons and wheel boxes in the hull frame (metres, forward = +y) and the
/// hull colour of each car id (0..1 RGB).
#[derive(crate::json::ToJson)]
struct CarShape {
    hull: Vec<Vec<[f64; 2]>>,
    wheels: Vec<[[f64; 2]; 4]>,
    colors: Vec<[f64; 3]>,
}

fn car_shape_value() -> CarShape {
    use crate::env::consts::*;
    let metres = |poly: &[[f64; 2]]| poly.iter().map(|&[x, y]| [x * SIZE, y * SIZE]).collect();
    CarShape {
        hull: vec![
            metres(&HULL_POLY1),
            metres(&HULL_POLY2),
            metres(&HULL_POLY3),
            metres(&HULL_POLY4),
        ],
        wheels: WHEEL_POS
            .iter()
            .map(|&[x, y]| {
                [
                    [x - WHEEL_W, y + WHEEL_R],
                    [x + WHEEL_W, y + WHEEL_R],
                    [x + WHEEL_W, y - WHEEL_R],
                    [x - WHEEL_W, y - WHEEL_R],
                ]
            })
            .collect(),
        colors: CAR_COLORS.to_vec(),
    }
}

/// The car's drawing: `{ hull: [[[x, y], …], …], wheels: [[[x, y] ×4], …], colors: [[r, g, b], …] }`.
#[wasm_bindgen(js_name = carShape)]
pub fn car_shape() -> Result<JsValue, JsError> {
    js_sys::JSON::parse(&crate::json::to_string(&car_shape_value()))
        .map_err(|_| JsError::new("carShape: not JSON"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn car_shape_is_in_metres() {
        let shape = car_shape_value();
        assert_eq!(
            shape.hull.iter().map(Vec::len).collect::<Vec<_>>(),
            [4, 4, 8, 4]
        );
        let front = shape.hull[0].iter().map(|p| p[1]).fold(f64::MIN, f64::max);
        assert!(
            (front - 2.6).abs() < 1e-12,
            "front wing at 130 SIZE units = 2.6 m"
        );
        assert_eq!(shape.wheels.len(), 4);
    }
}
