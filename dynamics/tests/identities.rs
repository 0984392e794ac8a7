//! Properties that hold for any correct floating-base model, checked without Pinocchio:
//! Ṁ = C + Cᵀ and every J̇ against central differences, the structure of M's first three
//! columns, RNEA against M a + C v + g, and the model loader's error handling.

mod common;

use common::{random_state, Rng};
use dynamics::spatial::{hat, Mat3};
use dynamics::*;
use nalgebra::{SMatrix, SVector};

type Nv = SVector<f64, 13>;

fn model() -> AerialManipulator {
    AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap()
}

/// Fourth-order central difference of `f` along the motion `x(t) = x ⊕ t v` (constant `v`).
fn fd<const R: usize, const C: usize>(
    x: &AerialManipulatorState,
    f: &mut dyn FnMut(&AerialManipulatorState) -> SMatrix<f64, R, C>,
) -> SMatrix<f64, R, C> {
    let h = 1e-3;
    let mut at = |t: f64| f(&integrate(x, &x.v, t));
    (at(-2.0 * h) - at(2.0 * h) + (at(h) - at(-h)) * 8.0) / (12.0 * h)
}

fn rel<const R: usize, const C: usize>(a: &SMatrix<f64, R, C>, b: &SMatrix<f64, R, C>) -> f64 {
    (a - b).norm() / b.norm().max(1e-12)
}

#[test]
fn mdot_equals_c_plus_ct() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(7);
    let mut worst: f64 = 0.0;
    for _ in 0..100 {
        let x = random_state(&model, &mut rng);
        let mut m_of = |s: &AerialManipulatorState| {
            forward_kinematics(&model, &mut data, s);
            crba(&model, &mut data);
            data.m
        };
        let mdot = fd(&x, &mut m_of);
        forward_kinematics(&model, &mut data, &x);
        coriolis(&model, &mut data);
        let e = rel(&(data.c + data.c.transpose()), &mdot);
        worst = worst.max(e);
    }
    eprintln!("Mdot vs C + C^T: worst relative error {worst:.2e}");
    assert!(worst < 1e-7, "Ṁ ≠ C + Cᵀ: {worst:e}");
}

#[test]
fn jacobian_derivatives_match_finite_differences() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(11);
    let (mut e_ee, mut e_com, mut e_rg): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for _ in 0..100 {
        let x = random_state(&model, &mut rng);
        let dj_ee = fd(&x, &mut |s| {
            forward_kinematics(&model, &mut data, s);
            ee_jacobian(&model, &mut data);
            data.jee
        });
        let dj_com = fd(&x, &mut |s| {
            forward_kinematics(&model, &mut data, s);
            center_of_mass(&model, &mut data);
            data.jcom
        });
        let dj_rg = fd(&x, &mut |s| {
            forward_kinematics(&model, &mut data, s);
            center_of_mass(&model, &mut data);
            com_body(&data).j_rg
        });
        forward_kinematics(&model, &mut data, &x);
        ee_jacobian(&model, &mut data);
        center_of_mass(&model, &mut data);
        e_ee = e_ee.max(rel(&data.djee, &dj_ee));
        e_com = e_com.max(rel(&data.djcom, &dj_com));
        e_rg = e_rg.max(rel(&com_body(&data).dj_rg, &dj_rg));
        // the position rates are the Jacobians times v
        let pe = fd(&x, &mut |s| {
            forward_kinematics(&model, &mut data, s);
            ee_jacobian(&model, &mut data);
            data.ee_p
        });
        forward_kinematics(&model, &mut data, &x);
        ee_jacobian(&model, &mut data);
        let jv = data.jee * x.v;
        assert!((pe - jv.fixed_rows::<3>(0)).norm() < 1e-7 * pe.norm().max(1.0));
    }
    eprintln!("J̇ vs central differences: ee {e_ee:.2e}, com {e_com:.2e}, r_g {e_rg:.2e}");
    assert!(e_ee < 1e-7 && e_com < 1e-7 && e_rg < 1e-7, "{e_ee:e} {e_com:e} {e_rg:e}");
}

#[test]
fn first_three_columns_of_m_are_m_i_hat_rg_jrg() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(3);
    let m = model.total_mass;
    assert!((m - 54.8).abs() < 1e-12);
    for _ in 0..100 {
        let x = random_state(&model, &mut rng);
        forward_kinematics(&model, &mut data, &x);
        crba(&model, &mut data);
        center_of_mass(&model, &mut data);
        let cb = com_body(&data);
        let top = data.m.fixed_view::<3, 3>(0, 0).into_owned();
        let mid = data.m.fixed_view::<3, 3>(3, 0).into_owned();
        let low = data.m.fixed_view::<7, 3>(6, 0).into_owned();
        assert!((top - Mat3::identity() * m).norm() < 1e-12 * m);
        assert!((mid - hat(&cb.r_g) * m).norm() < 1e-12 * m);
        assert!((low - cb.j_rg.transpose() * m).norm() < 1e-12 * m);
        // J_g = R_b [I, −hat(r_g), J_rg]
        let mut jg = SMatrix::<f64, 3, 13>::zeros();
        jg.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
        jg.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-hat(&cb.r_g)));
        jg.fixed_view_mut::<3, 7>(0, 6).copy_from(&cb.j_rg);
        assert!((x.r * jg - data.jcom).norm() < 1e-13);
        // ½ vᵀ M v from the bodies' spatial momenta
        let ke = 0.5 * x.v.dot(&(data.m * x.v));
        assert!((kinetic_energy(&model, &data) - ke).abs() < 1e-12 * ke.max(1.0));
        // M is symmetric positive definite
        assert_eq!(data.m, data.m.transpose());
        assert!(data.m.cholesky().is_some());
    }
}

#[test]
fn rnea_is_m_a_plus_c_v_plus_g_and_inverts_forward_dynamics() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(5);
    for _ in 0..50 {
        let x = random_state(&model, &mut rng);
        let a = Nv::from_fn(|_, _| rng.uniform(-3.0, 3.0));
        forward_kinematics(&model, &mut data, &x);
        crba(&model, &mut data);
        coriolis(&model, &mut data);
        gravity(&model, &mut data);
        let mut tau = Nv::zeros();
        rnea(&model, &mut data, &a, &mut tau);
        let expect = data.m * a + data.c * x.v + data.g;
        assert!((tau - expect).norm() < 1e-11 * expect.norm());
        let back = forward_dynamics(&model, &mut data, &x, &tau, &[]).unwrap();
        assert!((back - a).norm() < 1e-10 * a.norm());
        // gravity is J_gᵀ m g e3
        center_of_mass(&model, &mut data);
        let gg = data.jcom.transpose() * spatial::Vec3::new(0.0, 0.0, model.total_mass * model.gravity);
        assert!((gg - data.g).norm() < 1e-11 * gg.norm());
    }
}

#[test]
fn wrench_at_ee_equals_jacobian_transpose() {
    let model = model();
    let mut data = AerialManipulatorData::new(&model);
    let mut rng = Rng::new(9);
    let x = random_state(&model, &mut rng);
    forward_kinematics(&model, &mut data, &x);
    ee_jacobian(&model, &mut data);
    let (f, m) = (rng.vec3(30.0), rng.vec3(10.0));
    let w = ee_wrench(&model, &data, f, m);
    let mut tau = Nv::zeros();
    add_wrench(&model, &data, &w, &mut tau);
    let mut fw = SVector::<f64, 6>::zeros();
    fw.fixed_rows_mut::<3>(0).copy_from(&f);
    fw.fixed_rows_mut::<3>(3).copy_from(&m);
    assert!((tau - data.jee.transpose() * fw).norm() < 1e-12 * tau.norm());
}

const TREE: &str = r#"<?xml version="1.0"?>
<robot name="tree">
  <link name="base"><inertial><origin xyz="0.1 0 0"/><mass value="3"/><inertia ixx="0.2" ixy="0" ixz="0" iyy="0.3" iyz="0" izz="0.25"/></inertial></link>
  <link name="a"><inertial><origin xyz="0 0.2 0" rpy="0.1 0.2 0.3"/><mass value="1"/><inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.025"/></inertial></link>
  <link name="b"><inertial><origin xyz="0 0 0.3"/><mass value="0.7"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.004"/></inertial></link>
  <link name="c"><inertial><origin xyz="0.1 0.1 0"/><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0.002" iyy="0.012" iyz="0" izz="0.008"/></inertial></link>
  <link name="tool"><inertial><origin xyz="0 0 0.05"/><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="ja" type="revolute"><parent link="base"/><child link="a"/><origin xyz="0 0 -0.2" rpy="0.3 0 0"/><axis xyz="1 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>
  <joint name="jb" type="prismatic"><parent link="a"/><child link="b"/><origin xyz="0 0.4 0"/><axis xyz="0 0 1"/><limit lower="-0.2" upper="0.2" effort="10" velocity="1"/></joint>
  <joint name="jc" type="continuous"><parent link="base"/><child link="c"/><origin xyz="0.3 0 0" rpy="0 0.5 0"/><axis xyz="0 1 0"/></joint>
  <joint name="jt" type="fixed"><parent link="b"/><child link="tool"/><origin xyz="0 0 0.3" rpy="3.14159 0 0"/></joint>
</robot>"#;

#[test]
fn a_tree_with_prismatic_continuous_and_fixed_joints_is_consistent() {
    let model = Model::<3, 9>::from_urdf_str(TREE, "tool", &SVector::repeat(0.01)).unwrap();
    assert!((model.total_mass - 5.4).abs() < 1e-12);
    assert_eq!(model.subtree_end, [2, 2, 3]);
    let mut data = Data::new(&model);
    let mut rng = Rng::new(13);
    for _ in 0..30 {
        let x = random_state(&model, &mut rng);
        let h = 1e-6;
        let mut m_at = |s: &State<3, 9>| {
            forward_kinematics(&model, &mut data, s);
            crba(&model, &mut data);
            data.m
        };
        let mdot = (m_at(&integrate(&x, &x.v, h)) - m_at(&integrate(&x, &x.v, -h))) / (2.0 * h);
        forward_kinematics(&model, &mut data, &x);
        crba(&model, &mut data);
        coriolis(&model, &mut data);
        gravity(&model, &mut data);
        assert!((data.c + data.c.transpose() - mdot).norm() < 1e-7 * mdot.norm());
        let a = SVector::<f64, 9>::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let mut tau = SVector::<f64, 9>::zeros();
        rnea(&model, &mut data, &a, &mut tau);
        assert!((tau - (data.m * a + data.c * x.v + data.g)).norm() < 1e-11 * tau.norm());
        // the two branches do not couple in M
        assert_eq!(data.m[(6 + 2, 6)], 0.0);
        assert_eq!(data.m[(6 + 1, 6 + 2)], 0.0);
    }
}

#[test]
fn bad_descriptions_are_refused_with_the_culprit_named() {
    let arm = SVector::repeat(0.1);
    let neg = BUNDLED_URDF.replacen("<mass value=\"37.6\"/>", "<mass value=\"-1\"/>", 1);
    let e = AerialManipulator::from_urdf_str(&neg, "ee", &arm).unwrap_err();
    assert!(matches!(&e, ModelError::Mass { link, .. } if link == "helicopter"), "{e}");
    assert!(e.to_string().contains("helicopter") && e.to_string().contains("mass"));

    let npd = BUNDLED_URDF.replacen(r#"ixx="1.46" ixy="0" ixz="0" iyy="0.36""#, r#"ixx="-1.46" ixy="0" ixz="0" iyy="0.36""#, 1);
    let e = AerialManipulator::from_urdf_str(&npd, "ee", &arm).unwrap_err();
    assert!(matches!(&e, ModelError::Inertia { link, .. } if link == "helicopter"), "{e}");
    assert!(e.to_string().contains("positive definite"), "{e}");

    let tri = BUNDLED_URDF.replacen(r#"ixx="1.46" ixy="0" ixz="0" iyy="0.36""#, r#"ixx="0.5" ixy="0" ixz="0" iyy="0.36""#, 1);
    let e = AerialManipulator::from_urdf_str(&tri, "ee", &arm).unwrap_err();
    assert!(e.to_string().contains("triangle"), "{e}");

    let e = AerialManipulator::from_urdf_str(BUNDLED_URDF, "gripper", &arm).unwrap_err();
    assert_eq!(e, ModelError::UnknownFrame("gripper".into()));

    let e = Model::<6, 12>::from_urdf_str(BUNDLED_URDF, "ee", &SVector::repeat(0.1)).unwrap_err();
    assert_eq!(e, ModelError::Dofs { expected: 6, found: 7 });

    let e = AerialManipulator::from_urdf_file(std::path::Path::new("/nonexistent/robot.urdf"), "ee", &arm).unwrap_err();
    assert!(matches!(e, ModelError::Io(ref s) if s.contains("/nonexistent/robot.urdf")), "{e}");

    let e = AerialManipulator::from_urdf_str("<robot", "ee", &arm).unwrap_err();
    assert!(matches!(e, ModelError::Parse(_)), "{e}");

    let mut bad_arm = arm;
    bad_arm[3] = f64::NAN;
    let e = AerialManipulator::from_urdf_str(BUNDLED_URDF, "ee", &bad_arm).unwrap_err();
    assert!(e.to_string().contains("lwr_a4"), "{e}");
}

/// The plant's light CoM (no Jacobians, kinematics without derivatives) is the CoM and its
/// velocity of the full algorithm, `ẋ_g = J_g v`, bit for bit against the full one.
#[test]
fn light_center_of_mass_equals_full_one() {
    let model = model();
    let (mut full, mut light) = (AerialManipulatorData::new(&model), AerialManipulatorData::new(&model));
    let mut rng = Rng::new(11);
    for _ in 0..100 {
        let x = random_state(&model, &mut rng);
        forward_kinematics(&model, &mut full, &x);
        center_of_mass(&model, &mut full);
        kinematics::forward_kinematics_no_derivatives(&model, &mut light, &x);
        center_of_mass_position_velocity(&model, &mut light);
        assert_eq!(full.com, light.com);
        assert_eq!(full.com_velocity, light.com_velocity);
        assert!((full.jcom * x.v - light.com_velocity).norm() < 1e-13 * (1.0 + light.com_velocity.norm()));
    }
}
