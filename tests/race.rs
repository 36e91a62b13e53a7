//! Races run natively with the pretrained agents the page offers (www/agents/): every run ends
//! in a way that fits what the car did, the ranking follows the race's rule, a seed always races
//! the same, and a race of one agent is an evaluation episode of it.

use ensemble_racer::agent::race::{CarResult, Ending, Race, Seat};
use ensemble_racer::agent::{evaluate, AgentFile, Driver, EvalConfig};
use ensemble_racer::env::Action;

/// The driver of www/agents/`name`.json.
fn pretrained(name: &str) -> Driver {
    let path = format!("{}/www/agents/{name}.json", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("agent file");
    let (file, policy) = AgentFile::from_json(&text).expect("a valid agent file");
    Driver::from_file(&file, policy)
}

/// Races the pretrained agents `names` on the track of `seed` to the end; returns the results
/// and the ticks the race took.
fn race(names: &[&str], seed: u64, grass_terminates: bool) -> (Vec<CarResult>, u32) {
    let mut race = Race::new(grass_terminates, 1000);
    for name in names {
        race.add(Seat::Agent(Box::new(pretrained(name))))
            .expect("a seat");
    }
    race.start(seed).expect("starts");
    while !race.step(Action::default()).expect("steps") {}
    (race.results().expect("results"), race.steps())
}

/// A track on which the laps agent finishes its lap and, with grass ending on, the other two
/// leave the road, one of them after that lap.
const TRACK: u64 = 3;

#[test]
fn agents_race_to_endings_that_fit_are_ranked_and_race_the_same_on_the_same_seed() {
    let cars = ["laps", "sensor", "multistage"];
    for grass_terminates in [true, false] {
        let (results, ticks) = race(&cars, TRACK, grass_terminates);
        assert!(ticks <= 1000);
        for r in &results {
            assert!(r.ticks <= ticks && r.tiles <= r.tile_count, "{r:?}");
            match r.ending {
                Ending::Lap => assert_eq!(r.tiles, r.tile_count, "{r:?}"),
                Ending::TimeLimit => assert_eq!(r.ticks, 1000, "{r:?}"),
                Ending::Grass => assert!(grass_terminates && r.tiles < r.tile_count, "{r:?}"),
                Ending::OutOfBounds => assert_eq!(r.ticks, ticks, "{r:?}"),
                Ending::Running => panic!("the race ended with a car still running: {r:?}"),
            }
        }
        // The race lasts until the last run ends: a car that finished its lap does not end it.
        assert_eq!(ticks, results.iter().map(|r| r.ticks).max().unwrap_or(0));
        let ended = |why: Ending| results.iter().any(|r| r.ending == why);
        assert!(ended(Ending::Lap), "the laps agent finishes: {results:?}");
        assert_eq!(ended(Ending::Grass), grass_terminates, "{results:?}");

        let mut ranked = results.clone();
        ranked.sort_by_key(|r| r.place);
        let places: Vec<usize> = ranked.iter().map(|r| r.place).collect();
        assert_eq!(places, (1..=cars.len()).collect::<Vec<_>>());
        for pair in ranked.windows(2) {
            let (ahead, behind) = (&pair[0], &pair[1]);
            let lap = |r: &CarResult| r.ending == Ending::Lap;
            let fair = if lap(ahead) != lap(behind) {
                lap(ahead)
            } else if ahead.tiles != behind.tiles {
                ahead.tiles > behind.tiles
            } else {
                ahead.ticks <= behind.ticks
            };
            assert!(fair, "{ahead:?} is ranked ahead of {behind:?}");
        }

        assert_eq!(
            race(&cars, TRACK, grass_terminates),
            (results, ticks),
            "the same seed races the same"
        );
    }
}

#[test]
fn a_race_of_one_agent_is_an_evaluation_episode_of_it() {
    for seed in [0, 1] {
        let (results, _) = race(&["laps"], seed, false);
        let report = evaluate(
            &mut pretrained("laps"),
            &EvalConfig {
                episodes: 1,
                seed_start: seed,
                grass_terminates: false,
                max_steps: 1000,
            },
        )
        .expect("evaluates");
        let (raced, evaluated) = (&results[0], &report.per_episode[0]);
        assert_eq!(raced.ticks, evaluated.length, "seed {seed}");
        assert_eq!(raced.gym_score, evaluated.gym_score, "seed {seed}");
        assert_eq!(
            raced.ending == Ending::Lap,
            evaluated.lap_completed,
            "seed {seed}"
        );
    }
}
