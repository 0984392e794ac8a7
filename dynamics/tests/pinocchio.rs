//! Every quantity of the dynamics crate against Pinocchio on 128 random states
//! (fixtures written by `tools/pinocchio_fixtures.py`).

use dynamics::*;
use nalgebra::{DMatrix, SMatrix, SVector};
use serde::Deserialize;
use sha2::{Digest, Sha256};

type V = Vec<f64>;
type Mx = Vec<Vec<f64>>;

#[derive(Deserialize)]
struct Meta {
    urdf_sha256: String,
    armature: f64,
    total_mass: f64,
}

#[derive(Deserialize)]
#[allow(non_snake_case)] // field names as Pinocchio's fixture file spells them
struct Case {
    p: V,
    R: Mx,
    q: V,
    v: V,
    tau: V,
    f_base: V,
    m_base: V,
    f_ee: V,
    m_ee: V,
    M: Mx,
    C: Mx,
    g: V,
    com: V,
    vcom: V,
    acom_drift: V,
    Jcom: Mx,
    ee_R: Mx,
    ee_p: V,
    Jee: Mx,
    dJee: Mx,
    ddq: V,
}

#[derive(Deserialize)]
struct Fixtures {
    meta: Meta,
    cases: Vec<Case>,
}

fn mat(m: &Mx) -> DMatrix<f64> {
    DMatrix::from_fn(m.len(), m[0].len(), |i, j| m[i][j])
}
fn col(v: &V) -> DMatrix<f64> {
    DMatrix::from_column_slice(v.len(), 1, v)
}
fn d<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}
fn v3(v: &V) -> spatial::Vec3 {
    spatial::Vec3::new(v[0], v[1], v[2])
}

const TOL: f64 = 1e-10;

/// Relative error in the Frobenius norm (absolute below a unit scale for tiny references).
fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    (a - b).norm() / b.norm().max(1.0)
}

fn load() -> Fixtures {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/pinocchio.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn fixtures_match_the_bundled_urdf() {
    let f = load();
    let hash = format!("{:x}", Sha256::digest(BUNDLED_URDF.as_bytes()));
    assert_eq!(hash, f.meta.urdf_sha256, "URDF changed: rerun tools/pinocchio_fixtures.py");
    assert_eq!(f.meta.armature, DEFAULT_ARMATURE);
    let model = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
    assert!((model.total_mass - 54.8).abs() < 1e-12, "total mass {}", model.total_mass);
    assert!((f.meta.total_mass - 54.8).abs() < 1e-12);
    assert!(f.cases.len() >= 100);
}

#[test]
fn all_quantities_match_pinocchio() {
    let f = load();
    let model = AerialManipulator::bundled(f.meta.armature).unwrap();
    let mut data = AerialManipulatorData::new(&model);
    let mut worst: Vec<(&str, f64)> = Vec::new();
    fn note(worst: &mut Vec<(&'static str, f64)>, name: &'static str, e: f64) {
        match worst.iter_mut().find(|(n, _)| *n == name) {
            Some(w) => w.1 = w.1.max(e),
            None => worst.push((name, e)),
        }
    }
    for (i, c) in f.cases.iter().enumerate() {
        let x = AerialManipulatorState {
            p: v3(&c.p),
            r: spatial::Mat3::from_fn(|a, b| c.R[a][b]),
            q: SVector::from_column_slice(&c.q),
            v: SVector::from_column_slice(&c.v),
        };
        forward_kinematics(&model, &mut data, &x);
        crba(&model, &mut data);
        note(&mut worst, "M", rel(&d(&data.m), &mat(&c.M)));
        coriolis(&model, &mut data);
        note(&mut worst, "C", rel(&d(&data.c), &mat(&c.C)));
        gravity(&model, &mut data);
        note(&mut worst, "g", rel(&d(&data.g), &col(&c.g)));
        nonlinear_effects(&model, &mut data);
        let cvg = data.c * x.v + data.g;
        note(&mut worst, "nle = Cv + g", rel(&d(&data.nle), &d(&cvg)));
        center_of_mass(&model, &mut data);
        note(&mut worst, "com", rel(&d(&data.com), &col(&c.com)));
        note(&mut worst, "vcom", rel(&d(&data.com_velocity), &col(&c.vcom)));
        note(&mut worst, "Jcom", rel(&d(&data.jcom), &mat(&c.Jcom)));
        note(&mut worst, "dJcom v", rel(&d(&(data.djcom * x.v)), &col(&c.acom_drift)));
        ee_jacobian(&model, &mut data);
        note(&mut worst, "ee_R", rel(&d(&data.ee_r), &mat(&c.ee_R)));
        note(&mut worst, "ee_p", rel(&d(&data.ee_p), &col(&c.ee_p)));
        note(&mut worst, "Jee", rel(&d(&data.jee), &mat(&c.Jee)));
        note(&mut worst, "dJee", rel(&d(&data.djee), &mat(&c.dJee)));
        let tau = SVector::from_column_slice(&c.tau);
        let base = Wrench { body: BodyRef::Base, point: x.p, force: v3(&c.f_base), moment: v3(&c.m_base) };
        let ee = ee_wrench(&model, &data, v3(&c.f_ee), v3(&c.m_ee));
        let a = forward_dynamics(&model, &mut data, &x, &tau, &[base, ee]).unwrap();
        note(&mut worst, "ddq (crba+chol)", rel(&d(&a), &col(&c.ddq)));
        let a2 = aba(&model, &mut data, &x, &tau, &[base.to_body_force(), ee.to_body_force()]).unwrap();
        note(&mut worst, "ddq (aba)", rel(&d(&a2), &col(&c.ddq)));
        for (n, e) in &worst {
            assert!(*e <= TOL, "case {i}: {n} differs from Pinocchio by {e:e} (relative)");
        }
    }
    for (n, e) in &worst {
        eprintln!("{n:>14}: max relative error {e:.2e}");
    }
}
