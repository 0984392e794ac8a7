//! The packaged Trajectory FMU, loaded and stepped by an independent importer (the `fmi`
//! crate, rust-fmi): in `paper` mode its outputs are eq (28)–(33) written out here from the
//! paper (not the `trajectory` crate), at the communication points of any step; in `waypoints`
//! mode it passes through every waypoint at rest with its orientation (the quaternion turned
//! into a matrix here); FMU states restore it; a bad table fails initialization.

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::traits::FmiImport;

fn trajectory_fmu() -> std::path::PathBuf {
    static FMU: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();
    FMU.get_or_init(|| fmu_packager::package(fmu_packager::spec("Trajectory").unwrap(), None).expect("packaging the Trajectory FMU"))
        .clone()
}

fn names(base: &str, n: usize) -> Vec<String> {
    (1..=n).map(|k| format!("{base}[{k}]")).collect()
}

struct Fmu {
    import: Fmi2Import,
}

impl Fmu {
    fn new() -> Fmu {
        Fmu { import: fmi::import::from_path(trajectory_fmu()).expect("fmi crate imports the FMU") }
    }
    fn vr(&self, n: &str) -> u32 {
        self.import.model_description().model_variable_by_name(n).unwrap_or_else(|_| panic!("no variable {n}")).value_reference
    }
    fn vrs(&self, ns: &[String]) -> Vec<u32> {
        ns.iter().map(|n| self.vr(n)).collect()
    }
    /// An instance in initialization mode with the Reals and Integers set.
    fn instance(&self, reals: &[(&str, f64)], ints: &[(&str, i32)]) -> InstanceCS {
        let mut inst = self.import.instantiate_cs("traj", false, true).expect("instantiate");
        inst.setup_experiment(None, 0.0, None).unwrap();
        inst.enter_initialization_mode().unwrap();
        for &(n, x) in reals {
            inst.set_real(&[self.vr(n)], &[x]).unwrap();
        }
        for &(n, x) in ints {
            inst.set_integer(&[self.vr(n)], &[x]).unwrap();
        }
        inst
    }
}

/// Eq (28) with the constants used below: x_c + x_a and their first two derivatives.
fn paper_ee(t: f64, center: [f64; 3]) -> [[f64; 3]; 3] {
    let (ab, wb, d, aa, wa) = (0.5, 0.5, 0.045, 0.1, 3.0);
    let (sb, cb, sa, ca) = ((wb * t).sin(), (wb * t).cos(), (wa * t).sin(), (wa * t).cos());
    [
        [center[0] + ab * -sb + aa * sa, center[1] + ab * -cb + aa * ca, center[2] + ab * (sb + d * t) + aa * ca],
        [ab * -wb * cb + aa * wa * ca, ab * wb * sb - aa * wa * sa, ab * (wb * cb + d) - aa * wa * sa],
        [ab * wb * wb * sb - aa * wa * wa * sa, ab * wb * wb * cb - aa * wa * wa * ca, -ab * wb * wb * sb - aa * wa * wa * ca],
    ]
}

#[test]
fn paper_mode_is_the_papers_reference_at_every_communication_point() {
    let f = Fmu::new();
    let center = [0.4, 0.2, 1.1];
    let outs: Vec<u32> =
        ["traj.ee.position", "traj.ee.velocity", "traj.ee.acceleration"].iter().flat_map(|b| f.vrs(&names(b, 3))).collect();
    let (heading, com) = (f.vr("traj.heading"), f.vrs(&names("traj.com.position", 3)));
    // two clocks: k h with h = 1 ms, and t += h with h = 7 ms
    for (h, accumulate) in [(1e-3, false), (7e-3, true)] {
        let mut inst = f.instance(
            &[("reference.center[1]", 0.4), ("reference.center[2]", 0.2), ("reference.center[3]", 1.1), ("reference.yawRate", 0.3)],
            &[("mode", 1)],
        );
        inst.exit_initialization_mode().unwrap();
        let mut worst: f64 = 0.0;
        let mut t = 0.0;
        for k in 0..600 {
            let mut y = [0.0; 9];
            inst.get_real(&outs, &mut y).unwrap();
            let e = paper_ee(t, center);
            for i in 0..3 {
                for j in 0..3 {
                    worst = worst.max((y[3 * i + j] - e[i][j]).abs());
                }
            }
            let mut psi = [0.0];
            inst.get_real(&[heading], &mut psi).unwrap();
            assert!((psi[0] - 0.3 * t).abs() < 1e-14);
            // (33): x_d = x_c + R_z(0.3 t) r_o, r_o = (-0.3, 0, 0.6)
            let mut xd = [0.0; 3];
            inst.get_real(&com, &mut xd).unwrap();
            let (s, c) = (0.3 * t).sin_cos();
            let xc =
                [center[0] - 0.5 * (0.5 * t).sin(), center[1] - 0.5 * (0.5 * t).cos(), center[2] + 0.5 * ((0.5 * t).sin() + 0.045 * t)];
            let want = [xc[0] - 0.3 * c, xc[1] - 0.3 * s, xc[2] + 0.6];
            for i in 0..3 {
                worst = worst.max((xd[i] - want[i]).abs());
            }
            inst.do_step(t, h, true).unwrap();
            t = if accumulate { t + h } else { (k + 1) as f64 * h };
        }
        assert!(worst < 1e-13, "h = {h}: paper mode deviates from (28), (33) by {worst:e}");
    }
}

/// R of a unit quaternion (w, x, y, z), row-major.
fn quat_to_r(q: [f64; 4]) -> [f64; 9] {
    let [w, x, y, z] = q;
    [
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ]
}

/// One waypoint: time, position, quaternion (w, x, y, z), q3, heading.
type Row = (f64, [f64; 3], [f64; 4], f64, f64);

/// Three waypoints: 90° about z, then 45° about x (cos, sin of 22.5°).
const WAYPOINTS: [Row; 3] = [
    (0.0, [0.6, -0.4, 1.4], [1.0, 0.0, 0.0, 0.0], 0.0, 0.0),
    (2.0, [0.6, 0.6, 1.5], [std::f64::consts::FRAC_1_SQRT_2, 0.0, 0.0, std::f64::consts::FRAC_1_SQRT_2], 0.3, std::f64::consts::FRAC_PI_2),
    (5.0, [0.2, 0.1, 1.2], [0.9238795325112867, 0.3826834323650898, 0.0, 0.0], -0.2, 3.5),
];

fn waypoint_parameters() -> Vec<(String, f64)> {
    let mut p = Vec::new();
    for (k, (t, x, q, q3, psi)) in WAYPOINTS.iter().enumerate() {
        let w = format!("waypoint{}", k + 1);
        p.push((format!("{w}.time"), *t));
        for i in 0..3 {
            p.push((format!("{w}.position[{}]", i + 1), x[i]));
        }
        for i in 0..4 {
            p.push((format!("{w}.quaternion[{}]", i + 1), q[i]));
        }
        p.push((format!("{w}.q3"), *q3));
        p.push((format!("{w}.heading"), *psi));
    }
    p
}

#[test]
fn waypoints_mode_passes_every_waypoint_with_its_pose() {
    let f = Fmu::new();
    let params = waypoint_parameters();
    let reals: Vec<(&str, f64)> = params.iter().map(|(n, x)| (n.as_str(), *x)).collect();
    let mut inst = f.instance(&reals, &[("mode", 2), ("waypoints.count", 3)]);
    inst.exit_initialization_mode().unwrap();
    let pos = f.vrs(&names("traj.ee.position", 3));
    let vel = f.vrs(&names("traj.ee.velocity", 3));
    let r: Vec<u32> = (1..=3).flat_map(|i| (1..=3).map(move |j| format!("traj.ee.R[{i},{j}]"))).map(|n| f.vr(&n)).collect();
    let chains = [f.vr("traj.q3"), f.vr("traj.heading")];
    let passed = f.vr("waypoints.passed");
    let h = 0.01;
    for k in 0..=600 {
        let t = k as f64 * h;
        if let Some((_, x, q, q3, psi)) = WAYPOINTS.iter().find(|w| (w.0 - t).abs() < 1e-9) {
            let (mut p, mut v, mut rr, mut c) = ([0.0; 3], [0.0; 3], [0.0; 9], [0.0; 2]);
            inst.get_real(&pos, &mut p).unwrap();
            inst.get_real(&vel, &mut v).unwrap();
            inst.get_real(&r, &mut rr).unwrap();
            inst.get_real(&chains, &mut c).unwrap();
            let want = quat_to_r(*q);
            for i in 0..3 {
                assert!((p[i] - x[i]).abs() < 1e-12, "t = {t}: position {p:?} vs {x:?}");
            }
            for i in 0..9 {
                assert!((rr[i] - want[i]).abs() < 1e-12, "t = {t}: R {rr:?} vs {want:?}");
            }
            assert!((c[0] - q3).abs() < 1e-12 && (c[1] - psi).abs() < 1e-12, "t = {t}: q3, heading {c:?}");
            if t == 0.0 || t == 5.0 {
                assert!(v.iter().all(|a| a.abs() < 1e-12), "t = {t}: at rest, velocity {v:?}");
            }
            let mut n = [0];
            inst.get_integer(&[passed], &mut n).unwrap();
            assert_eq!(n[0] as usize, WAYPOINTS.iter().filter(|w| w.0 <= t + 1e-12).count());
        }
        inst.do_step(t, h, true).unwrap();
    }
}

#[test]
fn fmu_states_restore_the_trajectory() {
    let f = Fmu::new();
    let params = waypoint_parameters();
    let reals: Vec<(&str, f64)> = params.iter().map(|(n, x)| (n.as_str(), *x)).collect();
    let mut inst = f.instance(&reals, &[("mode", 2), ("waypoints.count", 3)]);
    inst.exit_initialization_mode().unwrap();
    let pos = f.vrs(&names("traj.com.snap", 3));
    for k in 0..100 {
        inst.do_step(k as f64 * 0.01, 0.01, true).unwrap();
    }
    let s = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&s).unwrap();
    let run = |inst: &mut InstanceCS| {
        let mut a = [0.0; 3];
        for k in 100..250 {
            inst.do_step(k as f64 * 0.01, 0.01, true).unwrap();
        }
        inst.get_real(&pos, &mut a).unwrap();
        a
    };
    let a = run(&mut inst);
    let s2 = inst.deserialize_fmu_state(&bytes).unwrap();
    fmi::traits::FmiStatus::ok(inst.set_fmu_state(&s2)).expect("set FMU state");
    let b = run(&mut inst);
    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
    assert!(a.iter().any(|x| *x != 0.0));
}

#[test]
fn a_bad_table_fails_initialization() {
    let f = Fmu::new();
    let mut params = waypoint_parameters();
    // waypoint 3 before waypoint 2
    params.iter_mut().find(|(n, _)| n == "waypoint3.time").unwrap().1 = 1.5;
    let reals: Vec<(&str, f64)> = params.iter().map(|(n, x)| (n.as_str(), *x)).collect();
    let mut inst = f.instance(&reals, &[("mode", 2), ("waypoints.count", 3)]);
    assert!(inst.exit_initialization_mode().is_err());
    // no waypoints at all
    let mut inst = f.instance(&[], &[("mode", 2)]);
    assert!(inst.exit_initialization_mode().is_err());
}
