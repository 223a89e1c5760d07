//! Rigid-body state and the leapfrog step with background damping.

use glam::{DMat3, DQuat, DVec3};

use crate::rotation::{free_rotor, rotate_world};

/// Per-body switches for what a scene does not need.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BodyFlags {
    /// Integrate the rotation (false: the orientation is frozen, torques are ignored).
    pub rotation: bool,
    /// Apply gravity.
    pub gravity: bool,
}

impl Default for BodyFlags {
    fn default() -> Self {
        BodyFlags {
            rotation: true,
            gravity: true,
        }
    }
}

/// The factors `((2 − αΔt)/(2 + αΔt), 2/(2 + αΔt))` of the implicit background damping
/// `v⁺ = v⁻ f₁ + (F/m) Δt f₂`: the viscous term `−αv` evaluated at the mean of the old and new
/// velocity. `α = 0` leaves the undamped scheme; `α = 2/Δt` gives `f₁ = 0`, the paper's
/// quasi-static relaxation (`v⁺ = F Δt/(2m)`, no velocity memory).
#[inline]
pub fn damping_factors(alpha: f64, dt: f64) -> (f64, f64) {
    let mut adt = alpha * dt;
    // `2.0 / dt * dt` may round to 2 ± 1 ulp: snap it, so α = 2/Δt removes memory exactly.
    if (adt - 2.0).abs() <= 4.0 * f64::EPSILON {
        adt = 2.0;
    }
    let d = 2.0 + adt;
    ((2.0 - adt) / d, 2.0 / d)
}

/// A rigid body in leapfrog form: position and orientation at step n, linear velocity and world
/// angular momentum at step n − ½ (SI units, world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidBody {
    /// Centre of mass at step n (m).
    pub position: DVec3,
    /// Orientation at step n, unit quaternion body to world.
    pub orientation: DQuat,
    /// Velocity at n − ½ (m/s).
    pub velocity: DVec3,
    /// Angular momentum at n − ½, world frame (kg m²/s).
    pub angular_momentum_world: DVec3,
    /// Angular velocity at n − ½, world frame (rad/s): taken at the middle of the last rotation
    /// step, the value consistent with `velocity` for contact laws.
    pub angular_velocity: DVec3,
    /// Mass (kg).
    pub mass: f64,
    /// Principal moments of inertia about the body axes (kg m²).
    pub inertia: DVec3,
    /// Switches.
    pub flags: BodyFlags,
    /// Total acceleration of the last step (m/s²), for [`RigidBody::velocity_now`].
    pub acceleration: DVec3,
    /// Torque of the last step (N m, world), for [`RigidBody::angular_velocity_now`].
    pub torque: DVec3,
}

impl RigidBody {
    /// A body at rest.
    pub fn new(
        position: DVec3,
        orientation: DQuat,
        mass: f64,
        inertia: DVec3,
        flags: BodyFlags,
    ) -> Self {
        RigidBody {
            position,
            orientation: orientation.normalize(),
            velocity: DVec3::ZERO,
            angular_momentum_world: DVec3::ZERO,
            angular_velocity: DVec3::ZERO,
            mass,
            inertia,
            flags,
            acceleration: DVec3::ZERO,
            torque: DVec3::ZERO,
        }
    }

    /// Velocity at the current step n (m/s), predicted from the half-step value and the last
    /// acceleration: `v_{n−½} + ½Δt a_{n−1}`, second-order accurate (for dashpots).
    pub fn velocity_now(&self, dt: f64) -> DVec3 {
        self.velocity + self.acceleration * (0.5 * dt)
    }

    /// Angular velocity at step n (rad/s, world): `I⁻¹(q_n) (L_{n−½} + ½Δt τ_{n−1})`.
    pub fn angular_velocity_now(&self, dt: f64) -> DVec3 {
        self.angular_velocity_now_with(&self.inverse_inertia(), dt)
    }

    /// [`RigidBody::angular_velocity_now`] with the inverse inertia of the current orientation
    /// already at hand (`inverse` from [`RigidBody::inverse_inertia`]; the same bits).
    pub fn angular_velocity_now_with(&self, inverse: &InverseInertia, dt: f64) -> DVec3 {
        if !self.flags.rotation {
            return DVec3::ZERO;
        }
        inverse.angular_velocity(self.angular_momentum_world + self.torque * (0.5 * dt))
    }

    /// True when the three principal moments are equal (a sphere): every axis is principal,
    /// so the world inertia is the scalar `I` whatever the orientation.
    pub fn is_isotropic(&self) -> bool {
        self.inertia.x == self.inertia.y && self.inertia.y == self.inertia.z
    }

    /// The world angular velocity `I⁻¹(q) L` (rad/s) of a world angular momentum `l`
    /// (kg m²/s) at the current orientation; `L · (1/I)` for an isotropic body.
    pub fn angular_velocity_of(&self, l: DVec3) -> DVec3 {
        self.inverse_inertia().angular_velocity(l)
    }

    /// The inverse inertia at the current orientation, built once for several momenta: the
    /// scalar `1/I` for an isotropic body, otherwise the tensor of
    /// [`RigidBody::inverse_inertia_world`].
    pub fn inverse_inertia(&self) -> InverseInertia {
        if self.is_isotropic() {
            InverseInertia::Isotropic(1.0 / self.inertia.x)
        } else {
            InverseInertia::World(self.inverse_inertia_world())
        }
    }

    /// World inverse inertia tensor `R I⁻¹ Rᵀ` at the current orientation (1/(kg m²)).
    pub fn inverse_inertia_world(&self) -> DMat3 {
        let r = DMat3::from_quat(self.orientation);
        let inv = DVec3::ONE / self.inertia;
        DMat3::from_cols(r.x_axis * inv.x, r.y_axis * inv.y, r.z_axis * inv.z) * r.transpose()
    }

    /// Sets the angular momentum (and the stored half-step angular velocity) from a world
    /// angular velocity (rad/s) at the current orientation.
    pub fn set_angular_velocity(&mut self, omega: DVec3) {
        let r = DMat3::from_quat(self.orientation);
        let body = r.transpose() * omega;
        self.angular_momentum_world = r * (body * self.inertia);
        self.angular_velocity = omega;
    }

    /// World angular momentum (kg m²/s).
    pub fn angular_momentum(&self) -> DVec3 {
        self.angular_momentum_world
    }

    /// Rotational kinetic energy `½ Σ L_bᵢ²/Iᵢ` (J).
    pub fn rotational_energy(&self) -> f64 {
        let lb = self.orientation.inverse() * self.angular_momentum_world;
        0.5 * (lb * lb / self.inertia).element_sum()
    }

    /// Translational kinetic energy `½ m v²` (J) of the stored (half-step) velocity.
    pub fn translational_energy(&self) -> f64 {
        0.5 * self.mass * self.velocity.length_squared()
    }

    /// Contact force plus gravity when the body's gravity flag is on (N).
    fn total_force(&self, force: DVec3, gravity: DVec3) -> DVec3 {
        if self.flags.gravity {
            force + gravity * self.mass
        } else {
            force
        }
    }

    /// Turns full-step initial velocities (`velocity`, `angular_momentum_world` at step 0) into
    /// the leapfrog's half-step values at −½, given the force and torque at step 0. Without this
    /// a run that starts with forces acting loses second order in its first step.
    pub fn start_half_step(&mut self, force: DVec3, torque: DVec3, gravity: DVec3, dt: f64) {
        let total = self.total_force(force, gravity);
        self.velocity -= total * (0.5 * dt / self.mass);
        self.acceleration = total / self.mass;
        self.torque = torque;
        if self.flags.rotation {
            self.angular_momentum_world -= torque * (0.5 * dt);
            self.angular_velocity = self.angular_velocity_of(self.angular_momentum_world);
        }
    }

    /// One step of length `dt` (s): `force` (N, without gravity) and `torque` (N m, world) act at
    /// step n; `gravity` (m/s²) is added when the body's flag is on; `alpha` (1/s) is the
    /// background damping rate, applied to both velocity and angular momentum in implicit form.
    /// Afterwards position and orientation are at n + 1, velocity and angular momentum at n + ½.
    pub fn step(&mut self, force: DVec3, torque: DVec3, gravity: DVec3, dt: f64, alpha: f64) {
        self.step_with_factors(force, torque, gravity, dt, damping_factors(alpha, dt));
    }

    /// [`RigidBody::step`] with the damping factors `(f1, f2)` of [`damping_factors`] computed
    /// once for many bodies (the same bits): a DEM step saves two divisions per grain.
    pub fn step_with_factors(
        &mut self,
        force: DVec3,
        torque: DVec3,
        gravity: DVec3,
        dt: f64,
        (f1, f2): (f64, f64),
    ) {
        let total = self.total_force(force, gravity);
        self.acceleration = total / self.mass;
        self.torque = torque;
        self.velocity = self.velocity * f1 + total * (dt * f2 / self.mass);
        self.position += self.velocity * dt;
        if self.flags.rotation {
            self.angular_momentum_world = self.angular_momentum_world * f1 + torque * (dt * f2);
            if self.is_isotropic() {
                // A sphere: ω = L/I is constant over the free flight and the world L is
                // unchanged, so one exact rotation in the world frame, no body-frame round trip.
                self.angular_velocity = self.angular_velocity_of(self.angular_momentum_world);
                self.orientation = rotate_world(self.orientation, self.angular_velocity * dt);
            } else {
                let mut l_body = self.orientation.inverse() * self.angular_momentum_world;
                self.angular_velocity =
                    free_rotor(&mut self.orientation, &mut l_body, self.inertia, dt);
                // The free rotor conserves the world angular momentum; recompute it from the
                // body frame so orientation and momentum stay consistent to round-off.
                self.angular_momentum_world = self.orientation * l_body;
            }
        }
    }
}

/// The inverse inertia of a body at one orientation: the map from a world angular momentum
/// (kg m²/s) to the world angular velocity (rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InverseInertia {
    /// An isotropic body (a sphere): `1/I` (1/(kg m²)), whatever the orientation.
    Isotropic(f64),
    /// The world tensor `R I⁻¹ Rᵀ` (1/(kg m²)).
    World(DMat3),
}

impl InverseInertia {
    /// `ω = I⁻¹ L` (rad/s, world) for the world angular momentum `l` (kg m²/s).
    #[inline]
    pub fn angular_velocity(&self, l: DVec3) -> DVec3 {
        match self {
            InverseInertia::Isotropic(inv) => l * *inv,
            InverseInertia::World(m) => *m * l,
        }
    }
}

/// Prescribed motion for a body of infinite mass (the pile): constant velocity and angular
/// velocity, no response to forces. The force on it is logged by the engine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematic {
    /// Position (m).
    pub position: DVec3,
    /// Orientation, body to world.
    pub orientation: DQuat,
    /// Prescribed velocity (m/s).
    pub velocity: DVec3,
    /// Prescribed angular velocity (rad/s, world); zero for the pile.
    pub angular_velocity: DVec3,
}

impl Kinematic {
    /// Advances the prescribed motion by `dt` (s).
    pub fn step(&mut self, dt: f64) {
        self.position += self.velocity * dt;
        let w = self.angular_velocity;
        if w != DVec3::ZERO {
            let angle = w.length() * dt;
            self.orientation =
                (DQuat::from_axis_angle(w.normalize(), angle) * self.orientation).normalize();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_free_sphere_turns_at_constant_spin_and_matches_the_general_rotor() {
        // A sphere spinning freely: ω = L/I stays constant, so after N steps the orientation is
        // the closed-form rotation by ω t. The same body with the moments 1e-9 apart takes the
        // general splitting rotor, which must agree to that order.
        let dt = 1e-4;
        let q0 = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, -0.5).normalize(), 0.7);
        let flags = BodyFlags {
            rotation: true,
            gravity: false,
        };
        let mut sphere = RigidBody::new(DVec3::ZERO, q0, 1.0, DVec3::splat(0.4), flags);
        let omega = DVec3::new(3.0, -1.0, 2.0);
        sphere.set_angular_velocity(omega);
        let mut nearly = RigidBody::new(
            DVec3::ZERO,
            q0,
            1.0,
            DVec3::new(0.4, 0.4 * (1.0 + 1e-9), 0.4 * (1.0 - 1e-9)),
            flags,
        );
        nearly.set_angular_velocity(omega);
        assert!(sphere.is_isotropic() && !nearly.is_isotropic());
        let l0 = sphere.angular_momentum_world;
        let steps = 1000;
        for _ in 0..steps {
            sphere.step(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, dt, 0.0);
            nearly.step(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, dt, 0.0);
        }
        let t = steps as f64 * dt;
        let exact = DQuat::from_axis_angle(omega.normalize(), omega.length() * t) * q0;
        assert!(sphere.orientation.dot(exact).abs() > 1.0 - 1e-13);
        assert!(sphere.orientation.dot(nearly.orientation).abs() > 1.0 - 1e-12);
        assert_eq!(sphere.angular_momentum_world, l0);
        assert!((sphere.angular_velocity - omega).length() < 1e-14 * omega.length());
        assert!((sphere.angular_velocity_now(dt) - omega).length() < 1e-14 * omega.length());
    }

    /// The inverse inertia built once maps a momentum back to it through the body-frame
    /// inertia (an independent route: `L = R (I ⊙ Rᵀω)`), and is `L/I` for a sphere.
    #[test]
    fn inverse_inertia_inverts_the_inertia_at_the_orientation() {
        let q = DQuat::from_axis_angle(DVec3::new(0.3, -1.0, 2.0).normalize(), 1.1);
        let flags = BodyFlags::default();
        let l = DVec3::new(2e-9, -1e-9, 5e-10);
        let body = RigidBody::new(DVec3::ZERO, q, 1.0, DVec3::new(2e-12, 3e-12, 5e-12), flags);
        let w = body.inverse_inertia().angular_velocity(l);
        let r = DMat3::from_quat(q);
        let back = r * ((r.transpose() * w) * body.inertia);
        assert!((back - l).length() <= 1e-14 * l.length(), "{back:?} {l:?}");
        assert_eq!(w, body.angular_velocity_of(l));
        let sphere = RigidBody::new(DVec3::ZERO, q, 1.0, DVec3::splat(4e-12), flags);
        assert_eq!(
            sphere.inverse_inertia(),
            InverseInertia::Isotropic(1.0 / 4e-12)
        );
        assert_eq!(
            sphere.inverse_inertia().angular_velocity(l),
            l * (1.0 / 4e-12)
        );
    }

    #[test]
    fn alpha_two_over_dt_removes_velocity_memory_and_zero_leaves_the_plain_scheme() {
        let dt = 5e-6;
        let mut b = RigidBody::new(
            DVec3::ZERO,
            DQuat::IDENTITY,
            2.0,
            DVec3::ONE,
            BodyFlags::default(),
        );
        b.velocity = DVec3::new(3.0, -1.0, 0.5);
        b.angular_momentum_world = DVec3::new(0.2, 0.1, -0.3);
        let (f, tau) = (DVec3::new(1.0, 2.0, 3.0), DVec3::new(-1.0, 0.5, 0.25));
        let mut damped = b;
        damped.step(f, tau, DVec3::ZERO, dt, 2.0 / dt);
        assert_eq!(damped.velocity, f * (dt / (2.0 * 2.0)));
        assert_eq!(
            damped
                .angular_momentum_world
                .to_array()
                .map(|x| (x * 1e12).round()),
            (tau * (dt / 2.0)).to_array().map(|x| (x * 1e12).round())
        );
        let mut plain = b;
        plain.step(f, tau, DVec3::ZERO, dt, 0.0);
        assert_eq!(plain.velocity, b.velocity + f * (dt / 2.0));
        assert_eq!(plain.position, plain.velocity * dt);
        // Gravity off means no gravity; rotation off freezes the orientation.
        let mut frozen = RigidBody::new(
            DVec3::ZERO,
            DQuat::IDENTITY,
            1.0,
            DVec3::ONE,
            BodyFlags {
                rotation: false,
                gravity: false,
            },
        );
        frozen.step(DVec3::ZERO, tau, DVec3::new(0.0, 0.0, -9.81), dt, 0.0);
        assert_eq!(frozen.velocity, DVec3::ZERO);
        assert_eq!(frozen.orientation, DQuat::IDENTITY);
    }

    #[test]
    fn kinematic_body_moves_as_prescribed() {
        let mut k = Kinematic {
            position: DVec3::ZERO,
            orientation: DQuat::IDENTITY,
            velocity: DVec3::new(0.0, 0.0, -0.25),
            angular_velocity: DVec3::ZERO,
        };
        for _ in 0..1000 {
            k.step(5e-6);
        }
        assert!((k.position.z + 0.25 * 5e-3).abs() < 1e-15);
        assert_eq!(k.orientation, DQuat::IDENTITY);
    }
}
