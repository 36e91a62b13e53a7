//! One car's controls for [`crate::env::Env::step`]: gym's `[steer, gas, brake]`, the ranges
//! they are checked against, and reading one from a line of text.

/// One car's controls, gym's `[steer, gas, brake]` (§4.3). Nominal ranges are steer −1..1
/// (+1 = right), gas 0..1 and brake 0..1, but like gym the env does not clip them: gas is
/// clipped by the car, steer saturates through the joint limit, brake ≥ 0.9 locks the wheels.
#[derive(Clone, Copy, Debug, Default, PartialEq, crate::json::ToJson, crate::json::FromJson)]
pub struct Action {
    /// Steering, +1 = full right.
    pub steer: f64,
    /// Throttle, 0..1.
    pub gas: f64,
    /// Brake, 0..1 (≥ 0.9 locks the wheels).
    pub brake: f64,
}

impl Action {
    /// The ranges each control takes: steer in [−1, 1], gas and brake in [0, 1].
    pub const RANGES: [(&'static str, f64, f64); 3] =
        [("steer", -1.0, 1.0), ("gas", 0.0, 1.0), ("brake", 0.0, 1.0)];

    /// The action `[steer, gas, brake]`, refused when a control is NaN or outside
    /// [`Action::RANGES`]; the message names the control and its value (in exponent form when
    /// the plain form is long, so a huge number is never echoed digit by digit).
    pub fn checked(v: [f64; 3]) -> Result<Action, String> {
        for (x, (name, lo, hi)) in v.into_iter().zip(Self::RANGES) {
            if !(lo..=hi).contains(&x) {
                let plain = x.to_string();
                let shown = if plain.len() <= 24 {
                    plain
                } else {
                    format!("{x:e}")
                };
                return Err(format!("{name} is {shown}; it must be in [{lo}, {hi}]"));
            }
        }
        Ok(Action {
            steer: v[0],
            gas: v[1],
            brake: v[2],
        })
    }

    /// Parses one CSV line `steer,gas,brake` (spaces around the numbers allowed). Refuses a
    /// line with another number of fields, a field that is not a number, NaN and values out of
    /// [`Action::RANGES`]; the message quotes at most a short excerpt of the line.
    pub fn from_csv(line: &str) -> Result<Action, String> {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != 3 {
            return Err(format!(
                "expected 3 numbers steer,gas,brake, got {} fields: '{}'",
                fields.len(),
                crate::text::excerpt(line)
            ));
        }
        let mut v = [0.0f64; 3];
        for (slot, (field, (name, _, _))) in v.iter_mut().zip(fields.iter().zip(Self::RANGES)) {
            *slot = field
                .parse()
                .map_err(|_| format!("{name} '{}' is not a number", crate::text::excerpt(field)))?;
        }
        Action::checked(v)
    }
}
