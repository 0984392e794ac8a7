//! WrenchSource's payload events: from each event's time (a communication point within the
//! edge tolerance of it counts as on it) `payload.mass` and `payload.com` are that event's, 0
//! before the first; out-of-order events and a payload too far from the end-effector are
//! initialization errors naming the event.

use fmi_export::{Context, Instance, Logger};
use fmu_wrench::{vrs, WrenchSource};

fn instance(events: &[(f64, f64, [f64; 3])]) -> Result<Instance<WrenchSource>, String> {
    let r = vrs();
    let ctx = Context { instance_name: "payloads".into(), resources: None };
    let mut i = Instance::<WrenchSource>::new(Logger::silent("payloads"), ctx).unwrap();
    i.setup_experiment(None, 0.0, None)?;
    i.enter_initialization_mode()?;
    i.set_integer(&[r.payload_count], &[events.len() as i32])?;
    for (e, (t, m, c)) in r.payloads.iter().zip(events) {
        i.set_real(&[e.time, e.mass, e.com, e.com + 1, e.com + 2], &[*t, *m, c[0], c[1], c[2]])?;
    }
    i.exit_initialization_mode()?;
    Ok(i)
}

fn payload(i: &mut Instance<WrenchSource>) -> [f64; 4] {
    let r = vrs();
    let mut out = [0.0; 4];
    i.get_real(&[r.payload_mass, r.payload_com, r.payload_com + 1, r.payload_com + 2], &mut out).unwrap();
    out
}

#[test]
fn the_latest_event_gives_the_payload() {
    // picked at 0.5 s, released at 1.5 s, steps of 0.1 s (t accumulated as k h)
    let mut i = instance(&[(0.5, 2.0, [0.05, 0.0, 0.02]), (1.5, 0.0, [0.0; 3])]).unwrap();
    assert_eq!(payload(&mut i), [0.0; 4]);
    for k in 0..20 {
        let t = k as f64 * 0.1;
        i.do_step(t, 0.1).unwrap();
        let now = (k + 1) as f64 * 0.1; // 0.1 * 5 = 0.5000000000000001: on the edge within tolerance
        let want = if (5..15).contains(&(k + 1)) { [2.0, 0.05, 0.0, 0.02] } else { [0.0; 4] };
        assert_eq!(payload(&mut i), want, "t = {now}");
    }
}

#[test]
fn bad_events_are_initialization_errors_naming_the_event() {
    let e = instance(&[(1.0, 2.0, [0.0; 3]), (0.5, 0.0, [0.0; 3])]).err().unwrap();
    assert!(e.contains("payload2.time = 0.5 is before payload1.time = 1"), "{e}");
    let e = instance(&[(1.0, 2.0, [0.4, 0.4, 0.0])]).err().unwrap();
    assert!(e.contains("payload1.com is 0.5657 m from the end-effector point, more than 0.5 m"), "{e}");
    let e = instance(&[(1.0, 11.0, [0.0; 3])]).err().unwrap();
    assert!(e.contains("value 11 for 'payload1.mass' is outside [0, 10]"), "{e}");
}
