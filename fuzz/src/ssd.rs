//! Target `ssd`: the native master's `SystemStructure.ssd` reader
//! (`amfmu_master::ssd::SystemStructure::parse`). The input up to its first NUL byte is the
//! SSD; what follows is the text of every file it binds parameters from (an `.ssv`).
//!
//! Rules: no panic; what it accepts is a system a master can run: a positive finite step,
//! finite times with the stop not before the start, unique component names, connections
//! between components that exist with finite factors and offsets, finite Real parameters.

use amfmu_master::ssd::{SystemStructure, Value};

pub fn check(data: &[u8]) {
    let cut = data.iter().position(|&b| b == 0).unwrap_or(data.len());
    let xml = String::from_utf8_lossy(&data[..cut]);
    let ssv = String::from_utf8_lossy(data.get(cut + 1..).unwrap_or(&[])).into_owned();
    let Ok(s) = SystemStructure::parse(&xml, &|_| Some(Ok(ssv.clone()))) else { return };
    assert!(s.step.is_finite() && s.step > 0.0, "accepted step {}", s.step);
    assert!(s.start_time.is_finite() && s.stop_time.is_finite(), "accepted times {} .. {}", s.start_time, s.stop_time);
    assert!(s.stop_time >= s.start_time, "accepted a stop time {} before the start time {}", s.stop_time, s.start_time);
    for (i, c) in s.components.iter().enumerate() {
        assert!(s.components[..i].iter().all(|d| d.name != c.name), "two components named '{}'", c.name);
        for (name, v) in &c.parameters {
            if let Value::Real(x) = v {
                assert!(x.is_finite(), "accepted {}.{name} = {x}", c.name);
            }
        }
    }
    for c in &s.connections {
        for e in [&c.start_element, &c.end_element] {
            assert!(s.component(e).is_some(), "a connection to unknown element '{e}'");
        }
        assert!(c.factor.is_finite() && c.offset.is_finite(), "accepted factor {} offset {}", c.factor, c.offset);
    }
}
