//! Target `resource_uri`: `fmuResourceLocation` as the FMUs read it
//! (`fmi_export::uri::resource_path` for both path syntaxes, and `fmi2Instantiate` +
//! initialization of the plant, which reads its URDF from there).
//!
//! Rules: no panic; a decoded Unix path is absolute, a Windows path a drive or UNC/root
//! path; decoding inverts an independent percent-encoder (below, RFC 3986: every byte but
//! the unreserved ones and `/` as `%XX`) for the input taken as a path; the plant's calls
//! return OK or an error with a log message.

use crate::sequence::{callbacks, messages};
use fmi_export::fmi_sys::fmi2::*;
use fmi_export::uri::{resource_path, PathStyle};
use fmi_export::{api, FmuModel};
use fmu_plant::PlantFmu;
use std::ffi::CString;

fn encode(path: &str) -> String {
    path.bytes()
        .map(|b| if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) { (b as char).to_string() } else { format!("%{b:02X}") })
        .collect()
}

pub fn check(data: &[u8]) {
    let s = String::from_utf8_lossy(data).replace('\0', "");
    for style in [PathStyle::Unix, PathStyle::Windows] {
        if let Ok(p) = resource_path(&s, style) {
            match style {
                PathStyle::Unix => assert!(p.starts_with('/'), "{s:?} decoded to the relative path {p:?}"),
                PathStyle::Windows => {
                    let b = p.as_bytes();
                    let drive = b.len() >= 3 && b[0].is_ascii_alphabetic() && b[1] == b':' && b[2] == b'\\';
                    assert!(drive || p.starts_with('\\'), "{s:?} decoded to the relative Windows path {p:?}");
                }
            }
            assert!(!p.contains('\0'), "{s:?} decoded to a path with a NUL byte");
        }
    }
    // the input as a path, encoded and decoded again
    let unix = format!("/{s}");
    assert_eq!(resource_path(&format!("file://{}", encode(&unix)), PathStyle::Unix), Ok(unix.clone()));
    assert_eq!(resource_path(&format!("file://localhost{}", encode(&unix)), PathStyle::Unix), Ok(unix));
    let windows = format!("C:\\{}", s.replace('/', "\\"));
    assert_eq!(resource_path(&format!("file:///C:/{}", encode(&s)), PathStyle::Windows), Ok(windows));
    // through the plant
    let cb = callbacks();
    let name = CString::new("uri").unwrap();
    let guid = CString::new(PlantFmu::description().guid.clone()).unwrap();
    let loc = CString::new(s).unwrap();
    // SAFETY: valid C strings and callbacks that outlive the instance; freed below.
    unsafe {
        let c = api::instantiate::<PlantFmu>(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), loc.as_ptr(), &cb, 0, 0);
        assert!(!c.is_null(), "fmi2Instantiate refused the resource location (it should warn and go on)");
        let before = messages();
        let mut st = api::setup_experiment::<PlantFmu>(c, 0, 0.0, 0.0, 0, 0.0);
        st = st.max(api::enter_initialization_mode::<PlantFmu>(c));
        st = st.max(api::exit_initialization_mode::<PlantFmu>(c));
        assert!(st != fmi2Status_fmi2Fatal, "initialization after this resource location: fmi2Fatal");
        assert!(st == fmi2Status_fmi2OK || messages() > before, "status {st} without a log message");
        api::free_instance::<PlantFmu>(c);
    }
}
