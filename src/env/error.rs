//! `EnvError`: why configuring or stepping the env failed.

use core::fmt;

use super::consts::MAX_CARS;
use super::outcome::Termination;

/// Errors from configuring or stepping the env.
#[derive(Clone, Debug, PartialEq)]
pub enum EnvError {
    /// `num_cars` was 0.
    NoCars,
    /// `num_cars` was above [`MAX_CARS`].
    TooManyCars {
        /// The requested number.
        requested: usize,
    },
    /// `max_steps` was 0.
    ZeroMaxSteps,
    /// `step` got a different number of actions than there are cars.
    WrongActionCount {
        /// Cars in the env.
        expected: usize,
        /// Actions given.
        got: usize,
    },
    /// An action channel was NaN or infinite.
    NonFiniteAction {
        /// Which car.
        car: usize,
        /// "steer", "gas" or "brake".
        channel: &'static str,
        /// The value.
        value: f64,
    },
    /// `step` was called after the episode ended.
    EpisodeDone {
        /// How it ended.
        termination: Termination,
    },
    /// A car index past the last car.
    NoSuchCar {
        /// The index asked for.
        car: usize,
        /// Cars in the env.
        num_cars: usize,
    },
    /// The observation could not be rendered (wrong buffer size, non-finite pose).
    Render(String),
}

impl fmt::Display for EnvError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EnvError::NoCars => write!(f, "num_cars is 0; use 1 to {MAX_CARS} cars"),
            EnvError::TooManyCars { requested } => {
                write!(f, "num_cars is {requested}; at most {MAX_CARS} cars are supported")
            }
            EnvError::ZeroMaxSteps => {
                write!(f, "max_steps is 0; use a positive step limit (gym uses 1000)")
            }
            EnvError::WrongActionCount { expected, got } => write!(
                f,
                "step got {got} action(s) but the env has {expected} car(s); pass one action per car"
            ),
            EnvError::NonFiniteAction {
                car,
                channel,
                value,
            } => write!(
                f,
                "action of car {car}: {channel} is {value}; every channel must be a finite number"
            ),
            EnvError::EpisodeDone { termination } => write!(
                f,
                "the episode has ended ({termination:?}); call reset before stepping again"
            ),
            EnvError::NoSuchCar { car, num_cars } => {
                write!(f, "car {car} does not exist; the env has {num_cars} car(s)")
            }
            EnvError::Render(m) => write!(f, "observation: {m}"),
        }
    }
}

impl std::error::Error for EnvError {}
