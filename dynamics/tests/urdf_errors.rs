//! URDFs with non-finite or absurd geometry, or no mass at all, are refused with a message
//! that names the joint or link, the value and the limit.

use dynamics::{AerialManipulator, BUNDLED_URDF, DEFAULT_ARMATURE, EE_FRAME};
use nalgebra::SVector;

fn load(urdf: &str) -> Result<AerialManipulator, String> {
    AerialManipulator::from_urdf_str(urdf, EE_FRAME, &SVector::repeat(DEFAULT_ARMATURE)).map_err(|e| e.to_string())
}

#[test]
fn bad_geometry_is_refused_naming_where() {
    let mount = r#"<origin xyz="0.052 0.0 0.167" rpy="3.141592653589793 0 0"/>"#;
    let inertial = r#"<origin xyz="-0.000638499331014356 5.02538509694617e-06 0.0482289968116927" rpy="0 0 0"/>"#;
    assert!(BUNDLED_URDF.contains(mount) && BUNDLED_URDF.contains(inertial));
    for (from, to, expect) in [
        (mount, r#"<origin xyz="nan 0 0" rpy="0 0 0"/>"#, "origin xyz coordinate NaN"),
        (mount, r#"<origin xyz="0 0 0" rpy="nan 0 0"/>"#, "origin rpy angle NaN"),
        (mount, r#"<origin xyz="1e308 0 0" rpy="0 0 0"/>"#, "origin xyz coordinate 1e308 (must be finite, |x| <= 1000 m)"),
        (inertial, r#"<origin xyz="inf 0 0" rpy="0 0 0"/>"#, "the inertial of link"),
    ] {
        let e = load(&BUNDLED_URDF.replacen(from, to, 1)).unwrap_err();
        assert!(e.contains(expect), "{e}");
        assert!(e.contains("joint '") || e.contains("link '"), "{e}");
    }
}

#[test]
fn a_massless_robot_says_so() {
    let urdf = regex_free_zero_masses(BUNDLED_URDF);
    let e = load(&urdf).unwrap_err();
    assert!(e.contains("total mass is 0 kg (must be > 0)"), "{e}");
}

/// Every `<mass value="..."/>` set to 0 and every inertia to zeros.
fn regex_free_zero_masses(s: &str) -> String {
    s.lines()
        .map(|l| {
            let t = l.trim_start();
            let ind = &l[..l.len() - t.len()];
            if t.starts_with("<mass ") {
                format!(r#"{ind}<mass value="0"/>"#)
            } else if t.starts_with("<inertia ") {
                format!(r#"{ind}<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>"#)
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}
