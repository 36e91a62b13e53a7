//! Every constant of the environment, named as in gym. docs/env.md gives each one's origin and
//! meaning in its section "1. Constants"; a "§" below cites another section of that page.
//! Units: metres, seconds, radians; "per step" means per physics step of `DT` seconds.

use core::f64::consts::PI;

/// Observation width and height in pixels (§1, §6.4).
pub const STATE_W: usize = 96;
/// Observation height in pixels.
pub const STATE_H: usize = 96;
/// The canvas every mode is drawn on before it is mapped onto the output (§6.1).
pub const WINDOW_W: f64 = 1000.0;
/// Canvas height.
pub const WINDOW_H: f64 = 800.0;
/// Track scale divisor.
pub const SCALE: f64 = 6.0;
/// Nominal track radius, m.
pub const TRACK_RAD: f64 = 900.0 / SCALE;
/// Out-of-bounds limit on |x| or |y| of the hull origin, m; also the half-size of the drawn field.
pub const PLAYFIELD: f64 = 2000.0 / SCALE;
/// Physics and frame rate, Hz.
pub const FPS: f64 = 50.0;
/// Physics step, s.
pub const DT: f64 = 1.0 / FPS;
/// Camera zoom (multiplied by SCALE), §6.1.
pub const ZOOM: f64 = 2.7;
/// Centre-line step length, m.
pub const TRACK_DETAIL_STEP: f64 = 21.0 / SCALE;
/// Largest heading change of the centre-line walk per step, rad.
pub const TRACK_TURN_RATE: f64 = 0.31;
/// Half-width of the road, m (the road is twice this wide).
pub const TRACK_WIDTH: f64 = 40.0 / SCALE;
/// Kerb width, m.
pub const BORDER: f64 = 8.0 / SCALE;
/// Consecutive same-sign turns needed for a kerb (§3.6).
pub const BORDER_MIN_COUNT: usize = 4;
/// Checkpoints of the track walk (§3.1).
pub const CHECKPOINTS: usize = 12;
/// Polar angle of the start line used to cut one lap out of the walk (§3.1, §3.3).
pub const START_ALPHA: f64 = -PI / 12.0;
/// Budget of centre-line steps in one generation attempt (§3.2).
pub const TRACK_WALK_BUDGET: u32 = 2500;
/// Grey of road tile 0 (tiles add 0.01·(i mod 3)), 0..1.
pub const ROAD_COLOR: f64 = 0.4;

/// Car geometry unit → metres (§1, §4.1).
pub const SIZE: f64 = 0.02;
/// Engine power: ω += DT·ENGINE_POWER·gas / WHEEL_MOMENT_OF_INERTIA / (|ω| + 5) (§4.4.4).
pub const ENGINE_POWER: f64 = 100_000_000.0 * SIZE * SIZE;
/// Wheel-spin inertia used by the tyre model (not the Box2D body inertia).
pub const WHEEL_MOMENT_OF_INERTIA: f64 = 4000.0 * SIZE * SIZE;
/// Tyre force cap on road, N.
pub const FRICTION_LIMIT: f64 = 1_000_000.0 * SIZE * SIZE;
/// Grip factor of a wheel touching no tile (§4.4.2): 0.6 → a 240 cap.
pub const GRASS_FRICTION_FACTOR: f64 = 0.6;
/// Tyre stiffness: force per unit of slip speed.
pub const TYRE_STIFFNESS: f64 = 205_000.0 * SIZE * SIZE;
/// ω removed per step by full braking, rad/s (no dt), scaled by the brake input (§4.4.5).
pub const BRAKE_FORCE: f64 = 15.0;
/// Brake input at and above which the wheels lock (§4.3).
pub const BRAKE_LOCK: f64 = 0.9;
/// Wheel (rolling) radius, m.
pub const WHEEL_R: f64 = 27.0 * SIZE;
/// Wheel half-width, m (the wheel box is 2·WHEEL_W × 2·WHEEL_R).
pub const WHEEL_W: f64 = 14.0 * SIZE;
/// Wheel centres in the hull frame, m: front-left, front-right, rear-left, rear-right (§2).
pub const WHEEL_POS: [[f64; 2]; 4] = [
    [-55.0 * SIZE, 80.0 * SIZE],
    [55.0 * SIZE, 80.0 * SIZE],
    [-55.0 * SIZE, -82.0 * SIZE],
    [55.0 * SIZE, -82.0 * SIZE],
];
/// Gas rises by at most this much per step on the rear wheels (§4.3).
pub const GAS_RISE_PER_STEP: f64 = 0.1;
/// Steering motor gain, (rad/s) per rad of error (§4.4.1).
pub const STEER_MOTOR_GAIN: f64 = 50.0;
/// Steering motor rate cap, rad/s.
pub const STEER_MOTOR_MAX_RATE: f64 = 3.0;
/// Steering joint limit, rad.
pub const STEER_LIMIT: f64 = 0.4;
/// Box2D's angular slop: how far past the joint limit the correction stops (§4.5).
pub const ANGULAR_SLOP: f64 = 2.0 / 180.0 * PI;
/// Box2D's translation cap per step, m → 100 m/s top speed (§4.5).
pub const MAX_TRANSLATION: f64 = 2.0;
/// Box2D's rotation cap per step, rad.
pub const MAX_ROTATION: f64 = 0.5 * PI;
/// Skin tolerance of a polygon contact: two 0.01 m polygon radii (§4.5).
pub const CONTACT_TOLERANCE: f64 = 0.02;

/// Mass of hull plus wheels as one rigid body, kg (§4.1, §4.6).
pub const CAR_MASS: f64 = 7.3019;
/// Yaw inertia of the combined body about its centre of mass.
pub const CAR_INERTIA: f64 = 19.1706;
/// Combined centre of mass in the hull frame, m.
pub const CAR_COM_LOCAL: [f64; 2] = [0.0, -0.08046];
/// Hull polygons in SIZE units, hull frame (§4.1): front wing, nose, cockpit, rear wing.
pub const HULL_POLY1: [[f64; 2]; 4] =
    [[-60.0, 130.0], [60.0, 130.0], [60.0, 110.0], [-60.0, 110.0]];
/// The nose trapezoid.
pub const HULL_POLY2: [[f64; 2]; 4] = [[-15.0, 120.0], [15.0, 120.0], [20.0, 20.0], [-20.0, 20.0]];
/// The cockpit octagon.
pub const HULL_POLY3: [[f64; 2]; 8] = [
    [25.0, 20.0],
    [50.0, -10.0],
    [50.0, -40.0],
    [20.0, -90.0],
    [-20.0, -90.0],
    [-50.0, -40.0],
    [-50.0, -10.0],
    [-25.0, 20.0],
];
/// The rear wing.
pub const HULL_POLY4: [[f64; 2]; 4] = [
    [-50.0, -120.0],
    [50.0, -120.0],
    [50.0, -90.0],
    [-50.0, -90.0],
];

/// Episode step limit of the `TimeLimit` wrapper (§5.2).
pub const MAX_EPISODE_STEPS: u32 = 1000;
/// Reward paid once per tile per episode is TILE_REWARD_TOTAL / N.
pub const TILE_REWARD_TOTAL: f64 = 1000.0;
/// Reward per step (a penalty).
pub const STEP_PENALTY: f64 = 0.1;
/// Step reward that replaces the usual one when the car leaves the playfield (and, with the paper's
/// option, when it touches grass).
pub const CRASH_REWARD: f64 = -100.0;
/// Above this speed, m/s, the heading sensor and the camera follow the velocity (§6.1, §9).
pub const VELOCITY_HEADING_MIN_SPEED: f64 = 0.5;
/// Most cars one environment takes (the multi-car env has no fixed limit; the product caps it).
pub const MAX_CARS: usize = 8;
/// Hull colours by car id, 0..1 RGB (§8).
pub const CAR_COLORS: [[f64; 3]; 8] = [
    [0.8, 0.0, 0.0],
    [0.0, 0.0, 0.8],
    [0.0, 0.8, 0.0],
    [0.0, 0.8, 0.8],
    [0.8, 0.8, 0.8],
    [0.0, 0.0, 0.0],
    [0.8, 0.0, 0.8],
    [0.8, 0.8, 0.0],
];
