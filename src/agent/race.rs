//! Races: one track, up to [`MAX_RACE_CARS`] cars, each driven by an agent (a loaded file or the
//! policy being trained, without exploration noise) or by a person at the keyboard. The page's
//! Watch, Race and Drive yourself all run one.
//!
//! Each car's run ends on its own: when it has visited every tile (its lap), or, with grass
//! ending on, when it is on the grass (it then brakes to a stop where it is). A car that finished
//! its lap drives on. The race goes on until every car's run has ended or the tick limit, and
//! [`Race::results`] ranks the cars by what they achieved, not by a shaped reward.

use crate::json::ToJson;

use super::eval::Driver;
use crate::config::error::TrainError;
use crate::env::{Action, Env, EnvConfig, EnvError, Termination};

/// Most cars in a race: enough for "baseline vs ensemble vs you", few enough to follow.
pub const MAX_RACE_CARS: usize = 4;

/// Who drives one car.
pub enum Seat {
    /// An agent, acting without exploration noise.
    Agent(Box<Driver>),
    /// A person: the car takes the action passed to [`Race::step`].
    Human,
}

/// How one car's run ended, or that it goes on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ToJson)]
pub enum Ending {
    /// Every tile visited.
    Lap,
    /// On the grass, with grass ending on.
    Grass,
    /// The race's tick limit.
    TimeLimit,
    /// A car left the playfield, which ends the env's episode for every car.
    OutOfBounds,
    /// Not ended yet.
    Running,
}

impl Ending {
    /// The name the page shows (the same as in the results' JSON).
    pub fn name(self) -> &'static str {
        match self {
            Ending::Lap => "Lap",
            Ending::Grass => "Grass",
            Ending::TimeLimit => "TimeLimit",
            Ending::OutOfBounds => "OutOfBounds",
            Ending::Running => "Running",
        }
    }
}

/// How one car's run ended (or stands, while it goes on).
#[derive(Clone, Debug, PartialEq, ToJson)]
#[json(rename_all = "camelCase")]
pub struct CarResult {
    /// Index of the car (its seat and colour).
    pub car: usize,
    /// How its run ended.
    pub ending: Ending,
    /// Ticks until the run ended (or so far).
    pub ticks: u32,
    /// Tiles visited.
    pub tiles: usize,
    /// Tiles of the track.
    pub tile_count: usize,
    /// Gym's return: 1000/N per tile, −0.1 per tick (no −100: gym has no grass ending).
    pub gym_score: f64,
    /// Place in the ranking, 1 = first.
    pub place: usize,
}

/// A race called out of order, or one the env or an agent refused; the message says what to do.
#[derive(Debug)]
pub enum RaceError {
    /// A car was added after [`Race::start`].
    Started,
    /// A car was added to a race that has [`MAX_RACE_CARS`].
    Full,
    /// [`Race::start`] was called before any car was added.
    NoCars,
    /// The race was stepped or read before [`Race::start`].
    NotStarted,
    /// The race was stepped after it ended.
    Over,
    /// The env refused (its options or the actions).
    Env(EnvError),
    /// An agent could not act.
    Agent(TrainError),
}

impl std::fmt::Display for RaceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RaceError::Started => f.write_str("cars must be added before start()"),
            RaceError::Full => write!(f, "a race has at most {MAX_RACE_CARS} cars"),
            RaceError::NoCars => f.write_str("add at least one car before start()"),
            RaceError::NotStarted => f.write_str("start() the race first"),
            RaceError::Over => f.write_str("the race is over: start() a new one"),
            RaceError::Env(e) => write!(f, "{e}"),
            RaceError::Agent(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for RaceError {}

/// A car's run as it stood when it ended.
#[derive(Clone, Copy, Debug)]
struct Ended {
    ending: Ending,
    ticks: u32,
    tiles: usize,
    gym_score: f64,
}

impl Ended {
    fn now(env: &Env, car: usize, ending: Ending) -> Ended {
        Ended {
            ending,
            ticks: env.steps(),
            tiles: env.visited_count(car),
            gym_score: env.total_reward(car),
        }
    }
}

/// What a car whose run ended on the grass does: stop where it is.
const PARKED: Action = Action {
    steer: 0.0,
    gas: 0.0,
    brake: 1.0,
};

/// Cars are added first ([`Race::add`]), then [`Race::start`] builds the env on a track;
/// [`Race::step`] advances every car by one tick. A started race can be started again, on any
/// track, with the same cars.
pub struct Race {
    seats: Vec<Seat>,
    grass_terminates: bool,
    max_steps: u32,
    env: Option<Env>,
    actions: Vec<Action>,
    /// Per car: how its run ended, once it has.
    ended: Vec<Option<Ended>>,
    done: bool,
}

impl Race {
    /// A race without cars. `grass_terminates`: a car's run ends on the grass, as in training
    /// (the paper's setting); `max_steps`: the tick limit (1000 in gym).
    pub fn new(grass_terminates: bool, max_steps: u32) -> Race {
        Race {
            seats: Vec::new(),
            grass_terminates,
            max_steps,
            env: None,
            actions: Vec::new(),
            ended: Vec::new(),
            done: false,
        }
    }

    /// Adds a car driven from `seat`; returns its index.
    pub fn add(&mut self, seat: Seat) -> Result<usize, RaceError> {
        if self.env.is_some() {
            return Err(RaceError::Started);
        }
        if self.seats.len() == MAX_RACE_CARS {
            return Err(RaceError::Full);
        }
        self.seats.push(seat);
        Ok(self.seats.len() - 1)
    }

    /// Builds the env for the cars added and starts on the track of `seed`.
    pub fn start(&mut self, seed: u64) -> Result<(), RaceError> {
        if self.seats.is_empty() {
            return Err(RaceError::NoCars);
        }
        // The race ends each car's run itself (grass, lap); the env only keeps the tick limit.
        let mut env = Env::new(EnvConfig {
            num_cars: self.seats.len(),
            grass_terminates: false,
            max_steps: self.max_steps,
            lap_ends_episode: false,
        })
        .map_err(RaceError::Env)?;
        env.reset(seed);
        self.actions = vec![Action::default(); self.seats.len()];
        self.ended = vec![None; self.seats.len()];
        self.done = false;
        self.env = Some(env);
        Ok(())
    }

    /// Steps every car: agents act on the env, keyboard cars take `human`. Returns whether the
    /// race has ended: every car's run has, or the tick limit.
    pub fn step(&mut self, human: Action) -> Result<bool, RaceError> {
        if self.done {
            return Err(RaceError::Over);
        }
        let env = self.env.as_mut().ok_or(RaceError::NotStarted)?;
        for (i, seat) in self.seats.iter_mut().enumerate() {
            self.actions[i] = match (seat, self.ended[i]) {
                (
                    _,
                    Some(Ended {
                        ending: Ending::Grass,
                        ..
                    }),
                ) => PARKED,
                (Seat::Agent(driver), _) => driver.act(env, i).map_err(RaceError::Agent)?.0,
                (Seat::Human, _) => human,
            };
        }
        let outcome = env.step(&self.actions).map_err(RaceError::Env)?;
        for i in 0..self.seats.len() {
            if self.ended[i].is_some() {
                continue;
            }
            if env.lap_completed(i) {
                self.ended[i] = Some(Ended::now(env, i, Ending::Lap));
            } else if self.grass_terminates && env.sensors(i).on_grass {
                self.ended[i] = Some(Ended::now(env, i, Ending::Grass));
            }
        }
        if outcome.done {
            // The tick limit, or a car off the playfield: every run still going ends here.
            let why = match outcome.termination {
                Termination::OutOfBounds => Ending::OutOfBounds,
                _ => Ending::TimeLimit,
            };
            for (i, e) in self.ended.iter_mut().enumerate() {
                if e.is_none() {
                    *e = Some(Ended::now(env, i, why));
                }
            }
        }
        self.done = outcome.done || self.ended.iter().all(Option::is_some);
        Ok(self.done)
    }

    /// Every car's result so far, in car order, each with its place; running cars show where
    /// they stand.
    pub fn results(&self) -> Result<Vec<CarResult>, RaceError> {
        let env = self.env()?;
        let mut results: Vec<CarResult> = (0..self.seats.len())
            .map(|car| {
                let e = self.ended[car].unwrap_or_else(|| Ended::now(env, car, Ending::Running));
                CarResult {
                    car,
                    ending: e.ending,
                    ticks: e.ticks,
                    tiles: e.tiles,
                    tile_count: env.track().len(),
                    gym_score: e.gym_score,
                    place: 0,
                }
            })
            .collect();
        rank(&mut results);
        Ok(results)
    }

    /// Why the race ended: car 0's ending when it raced alone, else "TimeLimit" or
    /// "OutOfBounds" when the env's episode ended, else "AllDone"; "Running" while it goes on.
    pub fn termination(&self) -> &'static str {
        if !self.done {
            return "Running";
        }
        let ended = |why: Ending| {
            self.ended
                .iter()
                .any(|e| e.is_some_and(|e| e.ending == why))
        };
        match self.ended.as_slice() {
            [Some(only)] => only.ending.name(),
            _ if ended(Ending::TimeLimit) => "TimeLimit",
            _ if ended(Ending::OutOfBounds) => "OutOfBounds",
            _ => "AllDone",
        }
    }

    /// Cars in the race.
    pub fn num_cars(&self) -> usize {
        self.seats.len()
    }

    /// Whether car `car` is driven by an agent (else by the keyboard, or there is no such car).
    pub fn is_agent(&self, car: usize) -> bool {
        matches!(self.seats.get(car), Some(Seat::Agent(_)))
    }

    /// Ticks since start (0 before).
    pub fn steps(&self) -> u32 {
        self.env.as_ref().map_or(0, Env::steps)
    }

    /// The env of the race started last.
    pub fn env(&self) -> Result<&Env, RaceError> {
        self.env.as_ref().ok_or(RaceError::NotStarted)
    }

    /// The env with every seat, for showing what each agent proposes (its policy needs `&mut`
    /// for the nets' scratch buffers).
    pub fn env_and_seats(&mut self) -> Result<(&Env, &mut [Seat]), RaceError> {
        let env = self.env.as_ref().ok_or(RaceError::NotStarted)?;
        Ok((env, &mut self.seats))
    }
}

/// Orders results as a race ranks them: a finished lap first (sooner is better), then more
/// tiles, then fewer ticks for them.
fn rank(results: &mut [CarResult]) {
    let lap = |r: &CarResult| r.ending == Ending::Lap;
    let mut order: Vec<usize> = (0..results.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (&results[a], &results[b]);
        lap(y)
            .cmp(&lap(x))
            .then(y.tiles.cmp(&x.tiles))
            .then(x.ticks.cmp(&y.ticks))
            .then(a.cmp(&b))
    });
    for (place, i) in order.into_iter().enumerate() {
        results[i].place = place + 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Method, TrainConfig};
    use crate::train::Trainer;

    /// A noise-free driver of a fresh `method` learner with a tiny replay.
    fn untrained(method: Method) -> Seat {
        let mut cfg = TrainConfig::preset(method);
        cfg.policy.net.buffer_capacity = 100;
        let trainer = Trainer::new(cfg).expect("valid");
        Seat::Agent(Box::new(trainer.driver().expect("driver")))
    }

    const FULL_GAS: Action = Action {
        steer: 0.0,
        gas: 1.0,
        brake: 0.0,
    };

    #[test]
    fn a_race_steps_agents_and_the_keyboard_car_together() {
        let mut race = Race::new(false, 100);
        race.add(untrained(Method::Sensor)).expect("seat");
        race.add(Seat::Human).expect("seat");
        race.start(3).expect("start");
        for _ in 0..50 {
            race.step(FULL_GAS).expect("steps");
        }
        assert_eq!(race.steps(), 50);
        assert!(race.env().expect("env").car(1).speed() > 1.0);
        assert!(race.is_agent(0) && !race.is_agent(1) && !race.is_agent(2));
    }

    #[test]
    fn a_race_refuses_calls_out_of_order() {
        let mut race = Race::new(false, 10);
        assert!(matches!(race.step(FULL_GAS), Err(RaceError::NotStarted)));
        assert!(matches!(race.results(), Err(RaceError::NotStarted)));
        assert!(matches!(race.start(0), Err(RaceError::NoCars)));
        for _ in 0..MAX_RACE_CARS {
            race.add(Seat::Human).expect("seat");
        }
        assert_eq!(
            race.add(Seat::Human).unwrap_err().to_string(),
            "a race has at most 4 cars"
        );
        race.start(0).expect("start");
        assert!(matches!(race.add(Seat::Human), Err(RaceError::Started)));
        while !race.step(FULL_GAS).expect("steps") {}
        assert_eq!(race.steps(), 10);
        assert_eq!(race.termination(), "TimeLimit");
        assert!(matches!(race.step(FULL_GAS), Err(RaceError::Over)));
        race.start(0).expect("a new race with the same cars");
        assert_eq!(race.termination(), "Running");
        assert_eq!(race.steps(), 0);
    }

    fn result(car: usize, ending: Ending, ticks: u32, tiles: usize) -> CarResult {
        CarResult {
            car,
            ending,
            ticks,
            tiles,
            tile_count: 300,
            gym_score: 0.0,
            place: 0,
        }
    }

    #[test]
    fn a_race_ranks_laps_first_then_tiles_then_time() {
        let mut r = vec![
            result(0, Ending::Grass, 80, 40),
            result(1, Ending::Lap, 900, 300),
            result(2, Ending::TimeLimit, 1000, 250),
            result(3, Ending::Lap, 800, 300),
            result(4, Ending::Grass, 60, 40),
        ];
        rank(&mut r);
        let places: Vec<usize> = r.iter().map(|r| r.place).collect();
        assert_eq!(places, vec![5, 2, 3, 1, 4]);
    }

    #[test]
    fn a_car_on_the_grass_ends_its_own_run_and_the_race_goes_on() {
        let mut race = Race::new(true, 300);
        race.add(Seat::Human).expect("seat");
        race.add(untrained(Method::Laps)).expect("seat");
        race.start(3).expect("start");
        // The keyboard car steers hard right at full gas: it is on the grass within a second.
        let off_road = Action {
            steer: 1.0,
            gas: 1.0,
            brake: 0.0,
        };
        let mut ended_at = None;
        while !race.step(off_road).expect("steps") {
            let car0 = race.results().expect("results")[0].ending;
            if ended_at.is_none() && car0 != Ending::Running {
                ended_at = Some(race.steps());
            }
        }
        let results = race.results().expect("results");
        let ended_at = ended_at.expect("car 0 left the road while the race went on");
        assert_eq!(results[0].ending, Ending::Grass);
        assert_eq!(results[0].ticks, ended_at);
        assert!(
            race.steps() > ended_at + 10,
            "the race went on after car 0's end"
        );
        assert_ne!(results[1].ending, Ending::Running);
        // Parked: the grass car braked to a stop.
        assert!(race.env().expect("env").car(0).speed() < 1.0);
        let mut places: Vec<usize> = results.iter().map(|r| r.place).collect();
        places.sort_unstable();
        assert_eq!(places, vec![1, 2]);
        assert!(race.step(off_road).is_err(), "an ended race refuses steps");
    }
}
