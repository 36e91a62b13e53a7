//! The car of docs/env.md §4: hull plus four wheels, simulated as the single rigid body of §4.6 instead
//! of Box2D's five bodies and four joints. Every per-wheel rule of gym's `car_dynamics.py`
//! (§4.3, §4.4) is kept, and so are the Box2D behaviours that shape the trajectory (§4.5): the
//! one-step lag of the wheel velocities, contacts judged on the pose before integration, the
//! 2.0-per-step translation cap (100 m/s top speed), the π/2-per-step rotation cap and the way the
//! steering joint limit engages.
//!
//! State is kept at the centre of mass (COM) of the combined body; the getters report what gym
//! calls `hull.position` (the hull origin) and `hull.angle`.

use glam::DVec2;

use super::consts::*;
use super::geom::{self, sign};
use super::Action;

/// Index of the front-left wheel (§2); wheels 0 and 1 steer, 2 and 3 are driven.
pub const FRONT_LEFT: usize = 0;
/// Index of the rear-left wheel, the first driven one.
pub const REAR_LEFT: usize = 2;

/// Per-wheel state (§4.1 "Per-wheel state", plus the lagged velocity of §4.6).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Wheel {
    /// Engine input, 0..1, rear wheels only (§4.3).
    gas: f64,
    /// Brake input as given (unclipped, §4.3).
    brake: f64,
    /// Steering target of the joint motor, rad (front wheels only).
    steer: f64,
    /// Spin, rad/s.
    omega: f64,
    /// Accumulated spin angle, rad (drawing only).
    phase: f64,
    /// The world velocity Box2D would report for this wheel: set from the heading *before* the
    /// last rotation (§4.6 step 6).
    velocity: DVec2,
    /// True when the wheel box touched at least one tile at the last contact update. This is the
    /// wheel's tile set reduced to what friction reads (every tile has road_friction 1.0, §3.7).
    on_road: bool,
}

/// Where a wheel box is: its centre and the sin/cos of the wheel body's angle (its half-extents
/// are WHEEL_W × WHEEL_R).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelPose {
    /// Wheel centre, world, m.
    pub centre: DVec2,
    /// sin of the wheel body's angle.
    pub sin: f64,
    /// cos of the wheel body's angle.
    pub cos: f64,
}

impl WheelPose {
    /// The box's world corners.
    pub fn corners(&self) -> [DVec2; 4] {
        geom::oriented_box(self.centre, self.sin, self.cos, WHEEL_W, WHEEL_R)
    }
}

/// One car: the rigid-body state of §4.6 and the wheel state of §4.1.
#[derive(Clone, Debug, PartialEq)]
pub struct Car {
    /// Centre of mass of hull plus wheels, world, m.
    com: DVec2,
    /// COM velocity, m/s.
    velocity: DVec2,
    /// Hull angle, rad, gym convention (0 = north, CCW), never wrapped (as Box2D).
    angle: f64,
    /// Yaw rate, rad/s.
    angular_velocity: f64,
    /// sin and cos of `angle`, cached because every step and every getter needs them.
    sin: f64,
    cos: f64,
    /// Front wheel joint angle relative to the hull, rad (positive = left).
    steer_angle: f64,
    wheels: [Wheel; 4],
}

/// `local` (hull frame: +x right, +y forward) rotated into the world by an angle given as sin/cos.
#[inline]
fn rotate(local: DVec2, sin: f64, cos: f64) -> DVec2 {
    DVec2::new(local.x * cos - local.y * sin, local.x * sin + local.y * cos)
}

#[inline]
fn com_local() -> DVec2 {
    DVec2::new(CAR_COM_LOCAL[0], CAR_COM_LOCAL[1])
}

/// Wheel centre in the hull frame.
#[inline]
fn wheel_local(i: usize) -> DVec2 {
    DVec2::new(WHEEL_POS[i][0], WHEEL_POS[i][1])
}

impl Car {
    /// A car at rest whose hull origin is at `position` with hull angle `angle` (gym builds the
    /// hull at `track[0]` with angle `track[0].beta`, §4.1). Its wheels touch no tile until the first
    /// physics step updates the contacts, exactly like a freshly created Box2D body.
    pub fn new(position: DVec2, angle: f64) -> Car {
        let (sin, cos) = libm::sincos(angle);
        Car {
            com: position + rotate(com_local(), sin, cos),
            velocity: DVec2::ZERO,
            angle,
            angular_velocity: 0.0,
            sin,
            cos,
            steer_angle: 0.0,
            wheels: [Wheel::default(); 4],
        }
    }

    /// Applies an action the way gym's env does before `Car.step` (§4.3): steer target −steer on
    /// the front wheels (unclipped; the joint saturates it), gas clipped to [0, 1] and rising by at
    /// most 0.1 per step on the rear wheels (falling at once), brake stored unclipped on all four.
    /// The action must be finite (the env checks that).
    pub fn apply_action(&mut self, action: &Action) {
        for w in &mut self.wheels[FRONT_LEFT..REAR_LEFT] {
            w.steer = -action.steer;
        }
        let gas = action.gas.clamp(0.0, 1.0);
        for w in &mut self.wheels[REAR_LEFT..] {
            let diff = (gas - w.gas).min(GAS_RISE_PER_STEP);
            w.gas += diff;
        }
        for w in &mut self.wheels {
            w.brake = action.brake;
        }
    }

    /// One physics step of `DT` (§4.6 steps 2–7).
    ///
    /// `touches_road(wheel, pose)` is asked, for each wheel in index order, whether that wheel's
    /// box (at the pose this step starts from) touches any tile; the env also pays tile rewards
    /// there. The answer only affects friction from the *next* step on, which reproduces Box2D's
    /// contact timing (§4.5, §10 item 3).
    pub fn step(&mut self, mut touches_road: impl FnMut(usize, &WheelPose) -> bool) {
        // §4.4.1 / §4.6 step 2: steering motor; Box2D enables the joint limit only when the angle
        // is already at or past ±0.4 at the start of the step.
        let error = self.wheels[FRONT_LEFT].steer - self.steer_angle;
        let mut steer_rate =
            sign(error) * (STEER_MOTOR_GAIN * error.abs()).min(STEER_MOTOR_MAX_RATE);
        let limit_active = self.steer_angle.abs() >= STEER_LIMIT;
        if (self.steer_angle >= STEER_LIMIT && steer_rate > 0.0)
            || (self.steer_angle <= -STEER_LIMIT && steer_rate < 0.0)
        {
            steer_rate = 0.0;
        }

        // Front wheel bodies are turned by the joint angle at step start.
        let front_angle = self.angle + self.steer_angle;
        let (sin_front, cos_front) = libm::sincos(front_angle);

        // §4.6 step 3: tyre forces from the stored wheel velocities and stored contacts.
        let mut force = DVec2::ZERO;
        let mut torque = 0.0;
        let mut arms = [DVec2::ZERO; 4];
        for (i, w) in self.wheels.iter_mut().enumerate() {
            let (s, c) = if i < REAR_LEFT {
                (sin_front, cos_front)
            } else {
                (self.sin, self.cos)
            };
            let arm = rotate(wheel_local(i) - com_local(), self.sin, self.cos);
            arms[i] = arm;
            let f = tyre_force(w, s, c);
            force += f;
            torque += arm.perp_dot(f);
        }

        // §4.6 step 4: contacts on the pre-integration pose, kept for the next step's friction.
        for (i, w) in self.wheels.iter_mut().enumerate() {
            let (s, c) = if i < REAR_LEFT {
                (sin_front, cos_front)
            } else {
                (self.sin, self.cos)
            };
            let pose = WheelPose {
                centre: self.com + arms[i],
                sin: s,
                cos: c,
            };
            w.on_road = touches_road(i, &pose);
        }

        // §4.6 step 5: velocities, then Box2D's per-step translation and rotation caps.
        let mut velocity = self.velocity + force * (DT / CAR_MASS);
        let mut angular_velocity = self.angular_velocity + torque * (DT / CAR_INERTIA);
        let translation = velocity * DT;
        let t2 = translation.length_squared();
        if t2 > MAX_TRANSLATION * MAX_TRANSLATION {
            velocity *= MAX_TRANSLATION / t2.sqrt();
        }
        let rotation = angular_velocity * DT;
        if rotation * rotation > MAX_ROTATION * MAX_ROTATION {
            angular_velocity *= MAX_ROTATION / rotation.abs();
        }

        // §4.6 step 6, "the single most important detail": the wheel velocities Box2D reports
        // come from the anchors at the pose the step started from.
        for (w, arm) in self.wheels.iter_mut().zip(arms) {
            w.velocity = velocity + arm.perp() * angular_velocity;
        }

        // §4.6 step 7: pose.
        self.velocity = velocity;
        self.angular_velocity = angular_velocity;
        self.com += velocity * DT;
        self.set_angle(self.angle + angular_velocity * DT);
        self.steer_angle += steer_rate * DT;
        if limit_active {
            let max = STEER_LIMIT + ANGULAR_SLOP;
            self.steer_angle = self.steer_angle.clamp(-max, max);
        }
    }

    fn set_angle(&mut self, angle: f64) {
        self.angle = angle;
        (self.sin, self.cos) = libm::sincos(angle);
    }

    /// Moves the whole car by `delta` (contact resolution between cars, §8).
    pub(crate) fn translate(&mut self, delta: DVec2) {
        self.com += delta;
    }

    /// Applies an impulse `impulse` (N·s) at world point `point`; the stored wheel velocities get
    /// the same change so that the tyres see it next step (contact resolution, §8).
    pub(crate) fn apply_impulse(&mut self, impulse: DVec2, point: DVec2) {
        let dv = impulse / CAR_MASS;
        let dw = (point - self.com).perp_dot(impulse) / CAR_INERTIA;
        self.velocity += dv;
        self.angular_velocity += dw;
        for (i, w) in self.wheels.iter_mut().enumerate() {
            let arm = rotate(wheel_local(i) - com_local(), self.sin, self.cos);
            w.velocity += dv + arm.perp() * dw;
        }
    }

    /// Velocity of the car's material point at world `point`, m/s.
    pub(crate) fn point_velocity(&self, point: DVec2) -> DVec2 {
        self.velocity + (point - self.com).perp() * self.angular_velocity
    }

    /// Centre of mass of hull plus wheels, world, m.
    pub fn com(&self) -> DVec2 {
        self.com
    }

    /// Hull origin, world, m: what gym calls `hull.position`, which the sensors, the camera and
    /// the out-of-bounds test use.
    pub fn position(&self) -> DVec2 {
        self.com - rotate(com_local(), self.sin, self.cos)
    }

    /// Hull angle, rad (0 = north, CCW positive), not wrapped, as Box2D keeps it.
    pub fn angle(&self) -> f64 {
        self.angle
    }

    /// sin and cos of the hull angle (cached; saves callers the trig).
    pub fn angle_sin_cos(&self) -> (f64, f64) {
        (self.sin, self.cos)
    }

    /// Velocity of the centre of mass, m/s.
    pub fn velocity(&self) -> DVec2 {
        self.velocity
    }

    /// Speed of the centre of mass, m/s (≤ 100, the Box2D cap).
    pub fn speed(&self) -> f64 {
        self.velocity.length()
    }

    /// Yaw rate, rad/s (CCW positive).
    pub fn angular_velocity(&self) -> f64 {
        self.angular_velocity
    }

    /// Front wheel joint angle relative to the hull, rad; positive turns left (§2). Saturates near
    /// ±0.42 (§4.5).
    pub fn steer_angle(&self) -> f64 {
        self.steer_angle
    }

    /// Wheel spins ω, rad/s, in wheel order FL, FR, RL, RR (the HUD's "ABS" bars, §6.3).
    pub fn wheel_omega(&self) -> [f64; 4] {
        self.wheels.map(|w| w.omega)
    }

    /// Accumulated wheel spin angles, rad, for drawing the tread patches.
    pub fn wheel_phase(&self) -> [f64; 4] {
        self.wheels.map(|w| w.phase)
    }

    /// Wheel centres, world, m.
    pub fn wheel_positions(&self) -> [DVec2; 4] {
        let origin = self.position();
        core::array::from_fn(|i| origin + rotate(wheel_local(i), self.sin, self.cos))
    }

    /// Per wheel: true when its tile set is empty (grass grip 240 next step). Kerbs are not tiles,
    /// so a wheel on a kerb counts as on grass here (§3.6, §4.4.2).
    pub fn wheel_on_grass(&self) -> [bool; 4] {
        self.wheels.map(|w| !w.on_road)
    }

    /// Engine input of the rear wheels after the 0.1-per-step ramp, 0..1.
    pub fn gas(&self) -> f64 {
        self.wheels[REAR_LEFT].gas
    }

    /// Brake input as last applied (unclipped).
    pub fn brake(&self) -> f64 {
        self.wheels[FRONT_LEFT].brake
    }

    /// World corners of the four hull polygons (§4.1) at the current pose, for car–car contacts
    /// and the hull/tile recolouring.
    pub fn hull_polygons(&self) -> HullPolygons {
        let origin = self.position();
        let map = |p: &[f64; 2]| origin + rotate(DVec2::new(p[0], p[1]) * SIZE, self.sin, self.cos);
        HullPolygons {
            wing_front: HULL_POLY1.each_ref().map(map),
            nose: HULL_POLY2.each_ref().map(map),
            cockpit: HULL_POLY3.each_ref().map(map),
            wing_rear: HULL_POLY4.each_ref().map(map),
        }
    }

    /// World corners of the car's collision outline (see [`COLLISION_OUTLINE`]).
    pub fn collision_outline(&self) -> [DVec2; 8] {
        let origin = self.position();
        COLLISION_OUTLINE.map(|p| origin + rotate(DVec2::new(p[0], p[1]), self.sin, self.cos))
    }
}

/// The hull's four convex polygons in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HullPolygons {
    /// Front wing box.
    pub wing_front: [DVec2; 4],
    /// Nose trapezoid.
    pub nose: [DVec2; 4],
    /// Cockpit octagon.
    pub cockpit: [DVec2; 8],
    /// Rear wing box.
    pub wing_rear: [DVec2; 4],
}

impl HullPolygons {
    /// The polygons as slices, front to back.
    pub fn as_slices(&self) -> [&[DVec2]; 4] {
        [&self.wing_front, &self.nose, &self.cockpit, &self.wing_rear]
    }
}

/// The convex hull of the four hull polygons and the four (straight) wheel boxes, hull frame, m,
/// clockwise. Car–car contacts use this one convex shape: Box2D collides hull with hull and wheel
/// with hull, and one convex outline gives those contacts without letting thin parts (the 0.4 m
/// wing) tunnel through each other; the price is that wheel-on-wheel touches also count (§8).
pub const COLLISION_OUTLINE: [[f64; 2]; 8] = [
    [1.2, 2.6],
    [1.38, 2.14],
    [1.38, -2.18],
    [1.0, -2.4],
    [-1.0, -2.4],
    [-1.38, -2.18],
    [-1.38, 2.14],
    [-1.2, 2.6],
];

/// Outer radius of the car around its hull origin, m: the farthest hull corner (front wing tips,
/// (±1.2, 2.6)) — every hull polygon and wheel box lies within it. Used for cheap rejections.
pub const CAR_BOUND_RADIUS: f64 = 2.87;

/// §4.4 steps 2 and 4–9 for one wheel with wheel axes given by (`sin`, `cos`) of the wheel body
/// angle; returns the world force on the wheel centre (step 10).
#[inline]
fn tyre_force(w: &mut Wheel, sin: f64, cos: f64) -> DVec2 {
    let limit = if w.on_road {
        FRICTION_LIMIT
    } else {
        FRICTION_LIMIT * GRASS_FRICTION_FACTOR
    };
    let forw = DVec2::new(-sin, cos);
    let side = DVec2::new(cos, sin);
    let vf = forw.dot(w.velocity);
    let vs = side.dot(w.velocity);
    // Engine: a power-like law with a +5 regulariser.
    w.omega += DT * ENGINE_POWER * w.gas / WHEEL_MOMENT_OF_INERTIA / (w.omega.abs() + 5.0);
    if w.brake >= BRAKE_LOCK {
        w.omega = 0.0;
    } else if w.brake > 0.0 {
        let val = (BRAKE_FORCE * w.brake).min(w.omega.abs());
        w.omega += -sign(w.omega) * val;
    }
    w.phase += w.omega * DT;
    let mut f_force = (-vf + w.omega * WHEEL_R) * TYRE_STIFFNESS;
    let mut p_force = -vs * TYRE_STIFFNESS;
    let force = (f_force * f_force + p_force * p_force).sqrt();
    // Friction circle.
    if force > limit {
        f_force = f_force / force * limit;
        p_force = p_force / force * limit;
    }
    w.omega -= DT * f_force * WHEEL_R / WHEEL_MOMENT_OF_INERTIA;
    side * p_force + forw * f_force
}

#[cfg(test)]
mod tests;
