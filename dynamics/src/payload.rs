//! A point mass rigidly held at a frame of the robot (a payload at the end-effector): the
//! carrying body's mass properties with it, for every algorithm that reads them (CRBA, RNEA,
//! ABA, CoM, energy).

use crate::model::{BodyRef, Inertial, Model};
use crate::spatial::{Mat3, Vec3};

impl<const N: usize, const NV: usize> Model<N, NV> {
    /// Gives the body that carries `frame` the mass properties it has in `nominal` (this
    /// model without a payload) plus a point mass `mass` (kg) at `offset` (m, in the frame's
    /// axes from its origin), so that a new payload replaces the last one. A zero mass gives
    /// back `nominal`'s values exactly.
    pub fn set_point_mass(&mut self, nominal: &Self, frame: usize, mass: f64, offset: &Vec3) {
        let f = &nominal.frames[frame];
        let mut inertial = match f.body {
            BodyRef::Base => nominal.base.clone(),
            BodyRef::Link(k) => nominal.bodies[k].inertial.clone(),
        };
        let mut total = nominal.total_mass;
        if mass > 0.0 {
            let point = Inertial { mass, com: Vec3::zeros(), inertia: Mat3::zeros() };
            inertial.merge(&point, &Mat3::identity(), &(f.p + f.r * offset));
            total += mass;
        }
        match f.body {
            BodyRef::Base => self.base = inertial,
            BodyRef::Link(k) => self.bodies[k].inertial = inertial,
        }
        self.total_mass = total;
    }
}

#[cfg(test)]
mod tests {
    use crate::*;
    use nalgebra::SVector;

    /// Against the URDF path: the bundled robot with a fixed link of the payload's mass at the
    /// offset from `ee` (the loader merges fixed links into their parent), at random states.
    #[test]
    fn a_point_mass_is_a_fixed_link_with_that_mass() {
        let (mass, offset) = (2.0, spatial::Vec3::new(0.05, -0.02, 0.03));
        let link = format!(
            r#"<link name="payload"><inertial><origin xyz="0 0 0"/><mass value="{mass}"/><inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial></link>
<joint name="grasp" type="fixed"><parent link="ee"/><child link="payload"/><origin xyz="{} {} {}" rpy="0 0 0"/></joint>
</robot>"#,
            offset[0], offset[1], offset[2]
        );
        let text = BUNDLED_URDF.replace("</robot>", &link);
        let armature = SVector::repeat(DEFAULT_ARMATURE);
        let want = AerialManipulator::from_urdf_str(&text, EE_FRAME, &armature).unwrap();
        let nominal = AerialManipulator::bundled(DEFAULT_ARMATURE).unwrap();
        let mut got = nominal.clone();
        got.set_point_mass(&nominal, nominal.ee, mass, &offset);
        assert!((got.total_mass - nominal.total_mass - mass).abs() < 1e-12);
        let (mut dg, mut dw) = (AerialManipulatorData::new(&got), AerialManipulatorData::new(&want));
        for k in 0..20 {
            let mut x = AerialManipulatorState::zero();
            x.q = SVector::from_fn(|j, _| ((k * 7 + j) as f64 * 0.37).sin());
            x.v = SVector::from_fn(|j, _| ((k * 13 + j) as f64 * 0.61).cos());
            for (m, d) in [(&got, &mut dg), (&want, &mut dw)] {
                forward_kinematics(m, d, &x);
                crba(m, d);
                coriolis(m, d);
                gravity(m, d);
                center_of_mass(m, d);
            }
            assert!((dg.m - dw.m).norm() < 1e-12 * dw.m.norm(), "M");
            assert!((dg.c - dw.c).norm() < 1e-12 * dw.c.norm().max(1.0), "C");
            assert!((dg.g - dw.g).norm() < 1e-12 * dw.g.norm(), "g");
            assert!((dg.com - dw.com).norm() < 1e-13, "CoM");
        }
        // zero mass: the nominal model to the last bit
        got.set_point_mass(&nominal, nominal.ee, 0.0, &offset);
        assert_eq!(format!("{:?}", got.bodies), format!("{:?}", nominal.bodies));
        assert_eq!(got.total_mass.to_bits(), nominal.total_mass.to_bits());
    }
}
