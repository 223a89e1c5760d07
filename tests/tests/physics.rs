//! Closed-form mechanics of the contact laws and the integrator (issue 3): Hertz impacts,
//! restitution against damping, friction on an incline, tangential-spring invariances, the
//! torque-free asymmetric top, settling on a plane, and second-order convergence.

use glam::{DQuat, DVec3};
use micromorph_contact::{
    BodyMotion, ContactHistory, Law, Material, PairParameters, RelativeMotion, effective_mass,
    evaluate, restitution::restitution, torques,
};
use micromorph_geometry::{
    ContactGeometry, Ellipsoid, Plane, SolverOptions, ellipsoid_ellipsoid, ellipsoid_plane,
};
use micromorph_integrator::{BodyFlags, RigidBody, timestep};

/// A grain: shape and dynamics.
#[derive(Clone, Copy)]
struct Grain {
    axes: DVec3,
    body: RigidBody,
}

impl Grain {
    fn new(centre: DVec3, q: DQuat, axes: DVec3, density: f64) -> Self {
        let e = Ellipsoid::new(centre, q, axes).unwrap();
        Grain {
            axes,
            body: RigidBody::new(
                centre,
                q,
                e.mass(density),
                e.principal_inertia(density),
                BodyFlags::default(),
            ),
        }
    }
    fn shape(&self) -> Ellipsoid {
        Ellipsoid::new(self.body.position, self.body.orientation, self.axes).unwrap()
    }
}

/// What the contact law needs of a leapfrog body.
fn motion(b: &RigidBody, dt: f64) -> BodyMotion {
    BodyMotion {
        centre: b.position,
        velocity_half: b.velocity,
        angular_velocity_half: b.angular_velocity,
        velocity: b.velocity_now(dt),
        angular_velocity: b.angular_velocity_now(dt),
    }
}

/// The contact of a grain (body 1) with a wall at rest (body 2).
fn wall_contact(
    b: &RigidBody,
    geom: &ContactGeometry,
    params: &PairParameters,
    history: &mut ContactHistory,
    dt: f64,
) -> (DVec3, DVec3, f64) {
    let wall = BodyMotion::steady(geom.point2, DVec3::ZERO, DVec3::ZERO);
    let rel = RelativeMotion::new(geom.point, geom.normal, history, &motion(b, dt), &wall, dt);
    let r = evaluate(Law::HertzMindlin, params, geom, &rel, b.mass, history, dt);
    let f = -r.force;
    (f, (geom.point - b.position).cross(f), r.normal_force)
}

/// Forces on 1 and 2 from their contact (force, torque) and the geometry, or zero.
fn pair_forces(
    g1: &Grain,
    g2: &Grain,
    law: Law,
    params: &PairParameters,
    history: &mut ContactHistory,
    dt: f64,
) -> ((DVec3, DVec3), (DVec3, DVec3), ContactGeometry) {
    let warm = (history.normal != DVec3::ZERO).then_some(history.normal);
    let geom = ellipsoid_ellipsoid(&g1.shape(), &g2.shape(), warm, &SolverOptions::default());
    if !geom.overlaps() {
        *history = ContactHistory::default();
        return ((DVec3::ZERO, DVec3::ZERO), (DVec3::ZERO, DVec3::ZERO), geom);
    }
    let (b1, b2) = (&g1.body, &g2.body);
    let rel = RelativeMotion::new(
        geom.point,
        geom.normal,
        history,
        &motion(b1, dt),
        &motion(b2, dt),
        dt,
    );
    let m = effective_mass(b1.mass, b2.mass);
    let r = evaluate(law, params, &geom, &rel, m, history, dt);
    let (t1, t2) = torques(geom.point, b1.position, b2.position, r.force);
    ((-r.force, t1), (r.force, t2), geom)
}

fn quartz() -> Material {
    Material::new(2.9e10, 0.25, 2650.0).unwrap()
}

/// Head-on impact at relative speed `v`: returns (restitution, contact duration).
fn head_on(axes: DVec3, v: f64, zeta: f64, steps_per_contact: f64) -> (f64, f64, f64) {
    let m = quartz();
    let params = PairParameters::new(&m, &m, 0.5, zeta);
    let a = axes.x;
    let mut g1 = Grain::new(
        DVec3::new(-a - 1e-7, 0.0, 0.0),
        DQuat::IDENTITY,
        axes,
        m.density,
    );
    let mut g2 = Grain::new(
        DVec3::new(a + 1e-7, 0.0, 0.0),
        DQuat::IDENTITY,
        axes,
        m.density,
    );
    g1.body.velocity = DVec3::X * (0.5 * v);
    g2.body.velocity = -DVec3::X * (0.5 * v);
    // Theory time for the step size.
    // R* at the poles: both bodies' W there has radii b²/a and c²/a.
    let w = g1.shape().radius_of_curvature(DVec3::X);
    let det = |w: glam::DMat3| {
        w.x_axis.x * w.y_axis.y - w.x_axis.y * w.y_axis.x + w.y_axis.y * w.z_axis.z
            - w.y_axis.z * w.z_axis.y
            + w.x_axis.x * w.z_axis.z
            - w.x_axis.z * w.z_axis.x
    };
    let rstar = (det(w) * det(w) / det(w * 2.0)).sqrt();
    let closed = 0.5 * ((axes.y * axes.y / a) * (axes.z * axes.z / a)).sqrt();
    assert!((rstar - closed).abs() < 1e-12 * rstar);
    let mstar = effective_mass(g1.body.mass, g2.body.mass);
    let tc = timestep::hertz_collision_time(mstar, rstar, params.e_star, v);
    let dt = tc / steps_per_contact;
    assert!(
        dt.is_finite() && dt > 0.0,
        "tc {tc}, m* {mstar}, R* {rstar}"
    );
    let mut history = ContactHistory::default();
    let mut contact_steps = 0usize;
    let mut started = false;
    for _ in 0..(20.0 * steps_per_contact) as usize {
        let ((f1, t1), (f2, t2), geom) =
            pair_forces(&g1, &g2, Law::HertzMindlin, &params, &mut history, dt);
        if geom.overlaps() {
            contact_steps += 1;
            started = true;
        } else if started {
            break;
        }
        g1.body.step(f1, t1, DVec3::ZERO, dt, 0.0);
        g2.body.step(f2, t2, DVec3::ZERO, dt, 0.0);
    }
    let e = (g2.body.velocity.x - g1.body.velocity.x) / v;
    (e, contact_steps as f64 * dt, tc)
}

#[test]
fn head_on_impacts_are_elastic_and_last_the_hertz_time() {
    for (axes, name) in [
        (DVec3::splat(1e-3), "spheres"),
        (DVec3::new(2e-3, 1.6e-3, 1.2e-3), "ellipsoids along a"),
    ] {
        let (e, duration, tc) = head_on(axes, 0.2, 0.0, 400.0);
        eprintln!(
            "{name}: restitution {e:.8}, duration / Hertz {:.5}",
            duration / tc
        );
        assert!((e - 1.0).abs() < 1e-4, "{name}: restitution {e}");
        assert!(
            (duration / tc - 1.0).abs() < 0.01,
            "{name}: duration {duration:e} vs Hertz {tc:e}"
        );
    }
}

#[test]
fn restitution_follows_the_damping_relation() {
    for zeta in [0.05, 0.1, 0.2, 0.3] {
        let (e, _, _) = head_on(DVec3::splat(1e-3), 0.2, zeta, 200.0);
        let want = restitution(zeta);
        eprintln!("ζ = {zeta}: measured e = {e:.5}, relation {want:.5}");
        assert!(
            (e / want - 1.0).abs() < 0.02,
            "ζ = {zeta}: measured {e}, relation {want}"
        );
    }
}

/// A grain lying flat on the plane z = 0 under gravity tilted by `theta` about y, rotation off
/// (the per-body switch: a rolling ellipsoid on an incline has no static equilibrium to test).
/// Returns the mean acceleration along the slope over the second half, the largest excursion
/// from the mid-run position, and the number of sliding steps in the second half.
fn incline(theta: f64, mu: f64) -> (f64, f64, usize) {
    let soft = Material::new(1e8, 0.25, 2650.0).unwrap();
    let wall = Material::new(f64::INFINITY, 0.25, 2650.0).unwrap();
    let params = PairParameters::new(&soft, &wall, mu, 0.3);
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let g = 9.81;
    let gravity = DVec3::new(g * theta.sin(), 0.0, -g * theta.cos());
    let mut grain = Grain::new(
        DVec3::new(0.0, 0.0, axes.z - 1e-7),
        DQuat::IDENTITY,
        axes,
        soft.density,
    );
    grain.body.flags.rotation = false;
    let plane = Plane::new(DVec3::ZERO, DVec3::Z).unwrap();
    let dt = 2e-6;
    let mut history = ContactHistory::default();
    let steps = 60_000;
    let (mut v_mid, mut x_mid, mut excursion, mut slides) = (0.0, 0.0, 0.0f64, 0);
    for k in 0..steps {
        let b = &grain.body;
        let geom = ellipsoid_plane(&grain.shape(), &plane);
        let mut f = DVec3::ZERO;
        if geom.overlaps() {
            let wall = BodyMotion::steady(geom.point2, DVec3::ZERO, DVec3::ZERO);
            let rel =
                RelativeMotion::new(geom.point, geom.normal, &history, &motion(b, dt), &wall, dt);
            let r = evaluate(
                Law::HertzMindlin,
                &params,
                &geom,
                &rel,
                b.mass,
                &mut history,
                dt,
            );
            f = -r.force;
            if k >= steps / 2 && r.sliding {
                slides += 1;
            }
        } else {
            history = ContactHistory::default();
        }
        grain.body.step(f, DVec3::ZERO, gravity, dt, 0.0);
        if k == steps / 2 {
            (v_mid, x_mid) = (grain.body.velocity.x, grain.body.position.x);
        }
        if k > steps / 2 {
            excursion = excursion.max((grain.body.position.x - x_mid).abs());
        }
    }
    let t = (steps - 1 - steps / 2) as f64 * dt;
    ((grain.body.velocity.x - v_mid) / t, excursion, slides)
}

#[test]
fn incline_sticks_below_the_friction_angle_and_slides_above_it() {
    let mu = 0.5;
    // Below: no slip, the grain only vibrates on its tangential spring (sub-micron).
    let (_, excursion, slides) = incline(0.4f64.atan(), mu);
    assert!(
        slides == 0 && excursion < 1e-6,
        "stick: {slides} sliding steps, excursion {excursion:e} m"
    );
    let theta = 0.7f64.atan();
    let (a, _, slides) = incline(theta, mu);
    let want = 9.81 * (theta.sin() - mu * theta.cos());
    eprintln!("incline: a = {a:.6} m/s², g(sinθ − μcosθ) = {want:.6}");
    assert!(slides > 0);
    assert!(
        (a / want - 1.0).abs() < 0.01,
        "slide: a = {a}, g(sinθ − μcosθ) = {want}"
    );
}

#[test]
fn tangential_spring_turns_with_the_pair_and_creates_no_energy() {
    let m = quartz();
    let params = PairParameters::new(&m, &m, 0.5, 0.0);
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let e1 = Ellipsoid::new(DVec3::ZERO, DQuat::IDENTITY, axes).unwrap();
    let e2 = Ellipsoid::new(DVec3::new(4e-3 - 2e-6, 0.0, 0.0), DQuat::IDENTITY, axes).unwrap();
    let geom = ellipsoid_ellipsoid(&e1, &e2, None, &SolverOptions::default());
    let dt = 1e-7;
    let mut h = ContactHistory::default();
    // Load the spring by sliding body 2 along y (sticking).
    let mut r = evaluate(
        Law::HertzMindlin,
        &params,
        &geom,
        &RelativeMotion::uniform(DVec3::ZERO, 0.0),
        1e-5,
        &mut h,
        dt,
    );
    for _ in 0..20 {
        r = evaluate(
            Law::HertzMindlin,
            &params,
            &geom,
            &RelativeMotion::uniform(DVec3::new(0.0, 1e-3, 2e-4), 0.0),
            1e-5,
            &mut h,
            dt,
        );
    }
    assert!(!r.sliding);
    let ft0 = r.tangential_force;
    // Turn the pair rigidly about z (in-plane) and about the normal (twist), 300 small steps.
    let omega = DVec3::new(0.0, 0.0, 50.0);
    let mut q = DQuat::IDENTITY;
    let twist = 30.0;
    for _ in 0..300 {
        q = DQuat::from_axis_angle(omega.normalize(), omega.length() * dt)
            * DQuat::from_axis_angle(q * DVec3::X, twist * dt)
            * q;
        let (a, b) = (
            Ellipsoid::new(q * e1.center(), q, axes).unwrap(),
            Ellipsoid::new(q * e2.center(), q, axes).unwrap(),
        );
        let g = ellipsoid_ellipsoid(&a, &b, Some(h.normal), &SolverOptions::default());
        r = evaluate(
            Law::HertzMindlin,
            &params,
            &g,
            &RelativeMotion::uniform(DVec3::ZERO, twist),
            1e-5,
            &mut h,
            dt,
        );
    }
    assert!(
        (r.tangential_force.length() / ft0.length() - 1.0).abs() < 1e-9,
        "{} vs {}",
        r.tangential_force.length(),
        ft0.length()
    );
    assert!((r.tangential_force - q * ft0).length() < 1e-6 * ft0.length());

    // Loading–unloading–reloading at fixed overlap: the work done on the spring never exceeds
    // what it stores plus what it dissipates, and a cycle below the slip limit is lossless.
    // Slip limit μFₙ/kₜ = μE*δ/(6G*) at this overlap.
    let slip_limit = params.friction * params.e_star * geom.depth / (6.0 * params.g_star);
    for (amplitude, slips) in [(0.3 * slip_limit, false), (3.0 * slip_limit, true)] {
        let mut h = ContactHistory::default();
        let mut work = 0.0;
        let mut dissipated = 0.0;
        let mut f_old = DVec3::ZERO;
        let n = 400;
        let mut any_slip = false;
        for k in 0..4 * n {
            // Triangle wave of the tangential displacement: 0 → +A → −A → 0.
            let dir = if k < n || k >= 3 * n { 1.0 } else { -1.0 };
            let v = DVec3::Y * (dir * amplitude / (n as f64 * dt));
            let r = evaluate(
                Law::HertzMindlin,
                &params,
                &geom,
                &RelativeMotion::uniform(v, 0.0),
                1e-5,
                &mut h,
                dt,
            );
            // Body 2 moves by v dt against the spring force on it (r.tangential_force).
            work -= 0.5 * (f_old + r.tangential_force).dot(v * dt);
            f_old = r.tangential_force;
            dissipated += r.dissipated;
            any_slip |= r.sliding;
        }
        let stored = 0.5
            * 8.0
            * params.g_star
            * (geom.effective_radius * geom.depth).sqrt()
            * h.tangential.length_squared();
        assert_eq!(any_slip, slips);
        let kt = 8.0 * params.g_star * (geom.effective_radius * geom.depth).sqrt();
        let energy_scale = 0.5 * kt * amplitude * amplitude;
        // No energy created: the work put in covers what is stored at the end.
        assert!(
            work - stored >= -1e-12 * energy_scale,
            "energy created: work {work:e}, stored {stored:e}"
        );
        // The law's own dissipation account matches the work balance (to the step's O(Δt)).
        assert!(
            (work - stored - dissipated).abs() <= 1e-4 * work.abs() + 1e-12 * energy_scale,
            "work {work:e}, stored {stored:e}, reported loss {dissipated:e}"
        );
        if !slips {
            assert!(
                work.abs() < 1e-12 * energy_scale,
                "elastic cycle lost {work:e}"
            );
        } else {
            assert!(dissipated > 0.0 && work > 0.0);
        }
    }
}

/// Complete elliptic integral of the first kind, K(k) = π / (2 AGM(1, √(1 − k²))).
fn elliptic_k(k: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (1.0 - k * k).sqrt());
    for _ in 0..40 {
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    std::f64::consts::PI / (2.0 * a)
}

#[test]
fn torque_free_asymmetric_top_conserves_and_flips_on_time() {
    let inertia = DVec3::new(1.0, 2.0, 3.0);
    let mut b = RigidBody::new(
        DVec3::ZERO,
        DQuat::IDENTITY,
        1.0,
        inertia,
        BodyFlags {
            rotation: true,
            gravity: false,
        },
    );
    let omega = DVec3::new(1e-3, 1.0, 1e-3);
    b.set_angular_velocity(omega);
    let (e0, l0) = (b.rotational_energy(), b.angular_momentum().length());
    let dt = std::f64::consts::TAU / omega.length() / 100.0;
    let steps = 1_000_000;
    let window = 10_000;
    let (mut first, mut last) = (0.0, 0.0);
    let mut crossings = Vec::new();
    let mut prev = (b.orientation.inverse() * b.angular_momentum_world).y;
    let mut max_q_err: f64 = 0.0;
    let mut max_l_err: f64 = 0.0;
    for k in 0..steps {
        b.step(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, dt, 0.0);
        let e = b.rotational_energy();
        if k < window {
            first += e / window as f64;
        }
        if k >= steps - window {
            last += e / window as f64;
        }
        max_q_err = max_q_err.max((b.orientation.length() - 1.0).abs());
        max_l_err = max_l_err.max((b.angular_momentum().length() / l0 - 1.0).abs());
        let ly = (b.orientation.inverse() * b.angular_momentum_world).y;
        if ly.signum() != prev.signum() {
            crossings.push((k as f64 + ly.abs() / (ly - prev).abs()) * dt); // linear interpolation
        }
        prev = ly;
    }
    let drift = (last - first) / e0;
    eprintln!("top: energy drift {drift:e}, |L| error {max_l_err:e}, |q| error {max_q_err:e}");
    assert!(drift.abs() <= 1e-6, "energy drift {drift:e}");
    assert!(max_l_err <= 1e-6, "|L| drift {max_l_err:e}");
    assert!(max_q_err <= 1e-12, "quaternion norm error {max_q_err:e}");
    // Landau–Lifshitz §37, M² > 2E I₂: ω₂ ∝ sn(τ), so it changes sign every 2K(k)/p.
    let (i1, i2, i3) = (inertia.x, inertia.y, inertia.z);
    let l2 = l0 * l0;
    let two_e = 2.0 * e0;
    let p = ((i3 - i2) * (l2 - two_e * i1) / (i1 * i2 * i3)).sqrt();
    let k2 = (i2 - i1) * (two_e * i3 - l2) / ((i3 - i2) * (l2 - two_e * i1));
    let half_period = 2.0 * elliptic_k(k2.sqrt()) / p;
    assert!(crossings.len() > 10, "{} flips", crossings.len());
    eprintln!(
        "top: {} flips, mean interval {:.6} s, analytic {:.6} s",
        crossings.len(),
        (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64,
        half_period
    );
    let measured = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    assert!(
        (measured / half_period - 1.0).abs() < 0.01,
        "flip interval {measured} vs {half_period}"
    );
}

#[test]
fn dropped_ellipsoid_settles_on_its_shortest_axis_with_its_weight() {
    let soft = Material::new(1e7, 0.25, 2650.0).unwrap();
    let wall = Material::new(f64::INFINITY, 0.25, 2650.0).unwrap();
    let params = PairParameters::new(&soft, &wall, 0.5, 0.3);
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let q = DQuat::from_rotation_x(0.6) * DQuat::from_rotation_y(0.4);
    let mut grain = Grain::new(DVec3::new(0.0, 0.0, 3e-3), q, axes, soft.density);
    let plane = Plane::new(DVec3::ZERO, DVec3::Z).unwrap();
    let gravity = DVec3::new(0.0, 0.0, -9.81);
    let dt = 2e-6;
    let mut history = ContactHistory::default();
    let mut normal_force = 0.0;
    for k in 0..400_000 {
        let b = &grain.body;
        let geom = ellipsoid_plane(&grain.shape(), &plane);
        let (mut f, mut tq) = (DVec3::ZERO, DVec3::ZERO);
        if geom.overlaps() {
            let (force, torque, fnorm) = wall_contact(b, &geom, &params, &mut history, dt);
            (f, tq, normal_force) = (force, torque, fnorm);
        } else {
            history = ContactHistory::default();
        }
        // Background damping after the first bounces, to reach rest in a test's time.
        let alpha = if k > 50_000 { 200.0 } else { 0.0 };
        grain.body.step(f, tq, gravity, dt, alpha);
    }
    let c_axis = grain.body.orientation * DVec3::Z;
    assert!(c_axis.z.abs() > 1.0 - 1e-6, "shortest axis {c_axis}");
    let weight = grain.body.mass * 9.81;
    eprintln!(
        "settled: c·z = {:.9}, contact force / weight = {:.9}",
        c_axis.z.abs(),
        normal_force / weight
    );
    assert!(
        (normal_force / weight - 1.0).abs() < 1e-6,
        "contact force {normal_force} vs weight {weight}"
    );
}

/// A colliding, spinning pair of ellipsoids, already touching at t = 0 (so no contact onset
/// falls between steps, an O(Δt^{5/2}) event whose phase makes error ratios erratic): the state
/// at `t_end`, inside the contact.
fn spinning_pair(dt: f64, t_end: f64, zeta: f64, mu: f64) -> [f64; 14] {
    let m = Material::new(1e8, 0.25, 2650.0).unwrap();
    let params = PairParameters::new(&m, &m, mu, zeta);
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let mut g1 = Grain::new(DVec3::ZERO, DQuat::from_rotation_z(0.3), axes, m.density);
    // Put body 2 along a common normal with a small overlap.
    let n = DVec3::new(1.0, 0.3, 0.1).normalize();
    let q2 = DQuat::from_rotation_y(0.5);
    let shape2 = Ellipsoid::new(DVec3::ZERO, q2, axes).unwrap();
    let c2 = g1.shape().support_point(n) - n * 2e-6 + shape2.support_point(n);
    let mut g2 = Grain::new(c2, q2, axes, m.density);
    g1.body.velocity = DVec3::new(0.3, 0.02, 0.0);
    g2.body.velocity = DVec3::new(-0.3, 0.0, 0.01);
    g1.body.set_angular_velocity(DVec3::new(0.0, 0.0, 300.0));
    g2.body.set_angular_velocity(DVec3::new(100.0, -50.0, 0.0));
    let mut history = ContactHistory::default();
    // Forces at step 0 (no time has passed: no tangential increment), then the leapfrog offset.
    let ((mut f1, mut t1), (mut f2, mut t2), _) =
        pair_forces(&g1, &g2, Law::HertzMindlin, &params, &mut history, 0.0);
    g1.body.start_half_step(f1, t1, DVec3::ZERO, dt);
    g2.body.start_half_step(f2, t2, DVec3::ZERO, dt);
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        g1.body.step(f1, t1, DVec3::ZERO, dt, 0.0);
        g2.body.step(f2, t2, DVec3::ZERO, dt, 0.0);
        let geom;
        ((f1, t1), (f2, t2), geom) =
            pair_forces(&g1, &g2, Law::HertzMindlin, &params, &mut history, dt);
        assert!(geom.overlaps(), "the pair separated before t_end");
    }
    // Positions (mm) and orientations at step N: the leapfrog's full-step quantities (its
    // velocities live at half steps, so comparing them across step sizes would compare times).
    let (a, b) = (g1.body, g2.body);
    let mut out = [0.0; 14];
    out[..3].copy_from_slice(&(a.position * 1e3).to_array());
    out[3..6].copy_from_slice(&(b.position * 1e3).to_array());
    out[6..10].copy_from_slice(&a.orientation.to_array());
    out[10..14].copy_from_slice(&b.orientation.to_array());
    out
}

#[test]
fn trajectories_converge_at_second_order() {
    // Damped (ζ = 0.1), sticking (μ = 10), spinning ellipsoids in contact: halving Δt cuts the
    // error 4×. With Coulomb slip active (μ = 0.5) the spring–slider's return mapping is first
    // order (measured 2.0×), as in every incremental-spring DEM code; see docs/physics.md.
    let t_end = 1e-4;
    let dt = 1e-6;
    for (zeta, mu) in [(0.0, 0.0), (0.1, 10.0)] {
        let reference = spinning_pair(dt / 64.0, t_end, zeta, mu);
        let err = |dt: f64| {
            let s = spinning_pair(dt, t_end, zeta, mu);
            s.iter()
                .zip(&reference)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
        };
        let (e1, e2) = (err(dt), err(dt / 2.0));
        let ratio = e1 / e2;
        eprintln!("convergence ζ {zeta}, μ {mu}: errors {e1:e}, {e2:e}, ratio {ratio:.3}");
        assert!(
            (3.5..=4.5).contains(&ratio),
            "ζ {zeta}, μ {mu}: errors {e1:e}, {e2:e}, ratio {ratio}"
        );
    }
}
