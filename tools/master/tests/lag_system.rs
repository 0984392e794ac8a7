//! The master on a real FMU without the harness: two `FirstOrderLag` FMUs (fmi-export/lag,
//! built by the packager) in a closed loop, `a.y → b.u` and `b.e → a.u` through a linear
//! transformation. `b` is a feedthrough component (its connected output `e = u − y` depends
//! on `u`), `a` is not (its `y` depends on no input), and `a.e` is an input-dependent output
//! of a non-feedthrough component: logged, it is read when each protocol may read it. Every
//! protocol's trajectory is compared bit for bit with the same protocol written out here by
//! hand on the lag's closed form; then the errors a bad system gets, and the CLI.

use amfmu_master::{run, ImportCache, Master, Options, Plan, System};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const H: f64 = 0.01;
const N: usize = 40;
const TA: f64 = 0.2;
const TB: f64 = 0.05;
const YA0: f64 = 1.0;
const YB0: f64 = -0.5;
const FACTOR: f64 = 0.5;
const OFFSET: f64 = 1.0;

fn lag_fmu() -> &'static [u8] {
    static FMU: OnceLock<Vec<u8>> = OnceLock::new();
    FMU.get_or_init(|| {
        let spec = fmu_packager::spec("FirstOrderLag").expect("the packager knows FirstOrderLag");
        let path = fmu_packager::package(spec, None).unwrap_or_else(|e| panic!("packaging FirstOrderLag: {e}"));
        std::fs::read(path).unwrap()
    })
}

fn ssd(components: &str, connections: &str) -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues"
  xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations" version="1.0" name="lags">
 <ssd:System name="S"><ssd:Elements>{components}</ssd:Elements><ssd:Connections>{connections}</ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="{}"><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
  <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="{H:?}"/></osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"#,
        N as f64 * H
    )
}

fn component(name: &str, params: &[(&str, &str)], connectors: &[(&str, &str)]) -> String {
    let ps: String = params.iter().map(|(n, v)| format!(r#"<ssv:Parameter name="{n}"><ssv:Real value="{v}"/></ssv:Parameter>"#)).collect();
    let cs: String =
        connectors.iter().map(|(n, k)| format!(r#"<ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>"#)).collect();
    format!(
        r#"<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" source="resources/FirstOrderLag.fmu">
  <ssd:Connectors>{cs}</ssd:Connectors><ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>
  <ssv:ParameterSet version="1.0" name="parameters"><ssv:Parameters>{ps}</ssv:Parameters></ssv:ParameterSet>
  </ssd:ParameterValues></ssd:ParameterBinding></ssd:ParameterBindings></ssd:Component>"#
    )
}

fn connection(a: &str, ac: &str, b: &str, bc: &str, transformation: &str) -> String {
    format!(
        r#"<ssd:Connection startElement="{a}" startConnector="{ac}" endElement="{b}" endConnector="{bc}">{transformation}</ssd:Connection>"#
    )
}

fn loop_ssd(ta: &str) -> String {
    let a = component("a", &[("T", ta), ("y0", &format!("{YA0:?}"))], &[("u", "input"), ("y", "output")]);
    let b = component("b", &[("T", &format!("{TB:?}")), ("y0", &format!("{YB0:?}"))], &[("u", "input"), ("e", "output"), ("ky", "output")]);
    let lin = format!(r#"<ssc:LinearTransformation factor="{FACTOR:?}" offset="{OFFSET:?}"/>"#);
    ssd(&(a + &b), &(connection("a", "y", "b", "u", "") + &connection("b", "e", "a", "u", &lin)))
}

fn write_ssp(dir: &Path, name: &str, ssd: &str, with_fmu: bool) -> PathBuf {
    let path = dir.join(name);
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    z.start_file("SystemStructure.ssd", opts).unwrap();
    z.write_all(ssd.as_bytes()).unwrap();
    if with_fmu {
        z.start_file("resources/FirstOrderLag.fmu", opts).unwrap();
        z.write_all(lag_fmu()).unwrap();
    }
    z.finish().unwrap();
    path
}

fn columns() -> Vec<(String, String)> {
    [("t", "t"), ("a", "y"), ("a", "e"), ("b", "e"), ("b", "y"), ("a.input", "u"), ("b.input", "u")]
        .iter()
        .map(|(s, v)| (s.to_string(), v.to_string()))
        .collect()
}

/// The lag's exact step, as the FMU computes it.
fn lag(y: f64, u: f64, t: f64) -> f64 {
    u + (y - u) * (-H / t).exp()
}

fn linear(e: f64) -> f64 {
    let mut v = e;
    v *= FACTOR;
    v += OFFSET;
    v
}

/// Each protocol written out on the closed form: the rows t, a.y, a.e, b.e, b.y, a.u, b.u.
fn expected(master: Master) -> Vec<[f64; 7]> {
    let (mut ya, mut yb) = (YA0, YB0);
    // initial exchange: a's outputs, then b's input set and its outputs read
    let mut ub = ya;
    let mut eb = ub - yb;
    let mut ua;
    let mut rows = Vec::new();
    for k in 0..=N {
        let t = k as f64 * H;
        let last = k == N;
        match master {
            Master::Feedthrough => {
                ub = ya;
                eb = ub - yb;
                ua = linear(eb);
                rows.push([t, ya, ua - ya, eb, yb, ua, ub]);
                if last {
                    break;
                }
                yb = lag(yb, ub, TB);
                ya = lag(ya, ua, TA);
            }
            Master::Gs => {
                yb = lag(yb, ub, TB);
                eb = ub - yb;
                ua = linear(eb);
                // a.e after a's step under ua: also for the last row (one more, unrecorded, step)
                let ya_next = lag(ya, ua, TA);
                rows.push([t, ya, ua - ya_next, eb, yb, ua, ub]);
                if last {
                    break;
                }
                ya = ya_next;
                ub = ya;
            }
            Master::Jacobi => {
                ua = linear(eb);
                ub = ya;
                let ya_next = lag(ya, ua, TA);
                rows.push([t, ya, ua - ya_next, eb, yb, ua, ub]);
                if last {
                    break;
                }
                yb = lag(yb, ub, TB);
                ya = ya_next;
                eb = ub - yb;
            }
        }
    }
    rows
}

#[test]
fn every_protocol_gives_its_trajectory_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_ssp(dir.path(), "lags.ssp", &loop_ssd(&format!("{TA:?}")), true);
    for master in Master::ALL {
        let mut sys = System::load(&path).unwrap();
        let plan = Plan { columns: columns(), ..Plan::default() };
        let o = run(&mut sys, &plan, &Options { master, ..Options::default() }).unwrap();
        assert!(!o.diverged, "{master:?}: {}", o.reason);
        assert_eq!(o.columns, ["t", "a.y", "a.e", "b.e", "b.y", "a.input.u", "b.input.u"]);
        let want = expected(master);
        assert_eq!(o.rows, want.len());
        for (k, w) in want.iter().enumerate() {
            let got = &o.data[k * 7..(k + 1) * 7];
            for (j, (g, w)) in got.iter().zip(w).enumerate() {
                assert!(g.to_bits() == w.to_bits(), "{master:?}: row {k}, column {}: {g} != {w}", o.columns[j]);
            }
        }
        assert!(o.time_in_fmus > 0.0 && o.time_in_fmus <= o.wall_time + 1.0);
        // the same system again after fmi2Reset: the same rows
        sys.reset().unwrap();
        let again = run(&mut sys, &plan, &Options { master, time_fmus: false, ..Options::default() }).unwrap();
        assert!(again.data.iter().zip(&o.data).all(|(a, b)| a.to_bits() == b.to_bits()), "{master:?} after reset");
        assert_eq!(again.time_in_fmus, 0.0);
    }
}

/// The lag loop's SSP with `pad` zero bytes after the FMU archive (zip readers skip them):
/// the same FMU in other bytes.
fn padded_lag_ssp(dir: &Path, name: &str, pad: usize) -> PathBuf {
    let path = dir.join(name);
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Stored);
    z.start_file("SystemStructure.ssd", opts).unwrap();
    z.write_all(loop_ssd(&format!("{TA:?}")).as_bytes()).unwrap();
    z.start_file("resources/FirstOrderLag.fmu", opts).unwrap();
    z.write_all(lag_fmu()).unwrap();
    z.write_all(&vec![0; pad]).unwrap();
    z.finish().unwrap();
    path
}

#[test]
fn systems_loaded_through_a_cache_import_each_fmu_once() {
    // two components of one FMU, three systems: one import; other bytes: another import
    let dir = tempfile::tempdir().unwrap();
    let path = write_ssp(dir.path(), "lags.ssp", &loop_ssd(&format!("{TA:?}")), true);
    let mut cache = ImportCache::new();
    let plan = Plan { columns: columns(), ..Plan::default() };
    let want = expected(Master::Jacobi);
    for round in 0..3 {
        let mut sys = System::load_cached(&path, &mut cache).unwrap();
        assert_eq!(cache.len(), 1, "round {round}");
        let o = run(&mut sys, &plan, &Options { master: Master::Jacobi, ..Options::default() }).unwrap();
        assert_eq!(o.data[(N) * 7 + 1].to_bits(), want[N][1].to_bits(), "round {round}");
    }
    // the same FMU with a trailing byte (zip readers skip it): other bytes, imported anew
    let other = padded_lag_ssp(dir.path(), "other.ssp", 1);
    let mut sys = System::load_cached(&other, &mut cache).unwrap();
    assert_eq!(cache.len(), 2);
    let o = run(&mut sys, &plan, &Options { master: Master::Jacobi, ..Options::default() }).unwrap();
    assert_eq!(o.data[(N) * 7 + 1].to_bits(), want[N][1].to_bits());
    drop(sys);
    // at most CAPACITY imports
    for k in 0..ImportCache::CAPACITY + 2 {
        let p = padded_lag_ssp(dir.path(), &format!("v{k}.ssp"), k + 2);
        System::load_cached(&p, &mut cache).unwrap();
        assert!(cache.len() <= ImportCache::CAPACITY);
    }
    assert_eq!(cache.len(), ImportCache::CAPACITY);
}

/// The mapped files of this process (Linux).
#[cfg(target_os = "linux")]
fn mapped(path: &Path) -> bool {
    let want = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    std::fs::read_to_string("/proc/self/maps").unwrap().lines().any(|l| l.ends_with(&*want.to_string_lossy()))
}

#[cfg(target_os = "linux")]
#[test]
fn a_cached_import_keeps_its_library_loaded_between_systems() {
    // a run's instances end with its system; the import's library stays loaded for the next
    // run (not mapped and initialized again per run), and is closed with the import
    let dir = tempfile::tempdir().unwrap();
    let path = padded_lag_ssp(dir.path(), "own.ssp", 97); // bytes of this test's own: its own import
    let mut cache = ImportCache::new();
    let plan = Plan { columns: columns(), ..Plan::default() };
    let mut sys = System::load_cached(&path, &mut cache).unwrap();
    run(&mut sys, &plan, &Options::default()).unwrap();
    drop(sys);
    let libs = cache.libraries();
    assert_eq!(libs.len(), 1);
    let lib = libs[0].clone();
    assert!(lib.is_file() && mapped(&lib), "{} is not loaded after its system ended", lib.display());
    let mut sys = System::load_cached(&path, &mut cache).unwrap();
    run(&mut sys, &plan, &Options::default()).unwrap();
    assert_eq!(cache.libraries(), std::slice::from_ref(&lib));
    drop(sys);
    let canonical = std::fs::canonicalize(&lib).unwrap();
    drop(cache);
    assert!(!mapped(&canonical), "{} is still loaded after its import was dropped", canonical.display());
    assert!(!lib.exists());
}

#[test]
fn a_shorter_horizon_and_the_default_plan() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_ssp(dir.path(), "lags.ssp", &loop_ssd(&format!("{TA:?}")), true);
    let mut sys = System::load(&path).unwrap();
    let plan = Plan::connectors(&sys);
    let o = run(&mut sys, &plan, &Options { t_end: Some(0.1), ..Options::default() }).unwrap();
    // t and every output connector, observed ones (b.ky) too
    assert_eq!(o.columns, ["t", "a.y", "b.e", "b.ky"]);
    assert_eq!(o.rows, 11);
    let want = expected(Master::Feedthrough);
    for k in 0..11 {
        assert_eq!(o.data[k * 4 + 1].to_bits(), want[k][1].to_bits());
        assert_eq!(o.data[k * 4 + 3].to_bits(), want[k][4].to_bits(), "ky = k y with k = 1");
    }
}

fn load_error(dir: &Path, name: &str, ssd: &str) -> String {
    match System::load(&write_ssp(dir, name, ssd, true)) {
        Ok(_) => panic!("{name}: loaded"),
        Err(e) => e,
    }
}

fn run_error(dir: &Path, name: &str, ssd: &str, plan: Option<Plan>) -> String {
    let mut sys = System::load(&write_ssp(dir, name, ssd, true)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let plan = plan.unwrap_or_else(|| Plan::connectors(&sys));
    match run(&mut sys, &plan, &Options::default()) {
        Ok(o) => panic!("{name}: ran ({} rows)", o.rows),
        Err(e) => e,
    }
}

#[test]
fn a_bad_system_gets_an_error_that_names_what_is_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let a = component("a", &[], &[]);
    let b = component("b", &[], &[]);
    // a parameter value the FMU refuses when set, and one it refuses at initialization
    let e = load_error(d, "negT.ssp", &loop_ssd("-1.0"));
    assert!(e.starts_with("FirstOrderLag.fmu: cannot set 'T' = -1.0: ") && e.contains("outside [0, 1000000]"), "{e}");
    let e = run_error(d, "zeroT.ssp", &loop_ssd("0.0"), None);
    assert!(e.starts_with("FirstOrderLag.fmu: initialization failed: ") && e.contains("'T' must be > 0"), "{e}");
    // an unknown parameter
    let e = load_error(d, "unknown.ssp", &ssd(&component("a", &[("nope", "1")], &[]), ""));
    assert_eq!(e, "FirstOrderLag.fmu has no variable 'nope'");
    // a connection into an output, out of an input, twice into one input
    let e = run_error(d, "into.ssp", &ssd(&(a.clone() + &b), &connection("a", "y", "b", "y", "")), None);
    assert_eq!(e, "connection b.y: not a Real input of FirstOrderLag.fmu");
    let e = run_error(d, "outof.ssp", &ssd(&(a.clone() + &b), &connection("a", "u", "b", "u", "")), None);
    assert_eq!(e, "connection a.u: not a Real output of FirstOrderLag.fmu");
    let twice = connection("a", "y", "b", "u", "") + &connection("a", "ky", "b", "u", "");
    let e = run_error(d, "twice.ssp", &ssd(&(a.clone() + &b), &twice), None);
    assert_eq!(e, "b.u is the end of two connections");
    // two feedthrough components feeding each other
    let algebraic = connection("a", "e", "b", "u", "") + &connection("b", "e", "a", "u", "");
    let e = run_error(d, "loop.ssp", &ssd(&(a.clone() + &b), &algebraic), None);
    assert_eq!(e, "algebraic loop between the feedthrough components a, b");
    // columns the system cannot give
    let cols =
        |c: &[(&str, &str)]| Some(Plan { columns: c.iter().map(|(s, v)| (s.to_string(), v.to_string())).collect(), ..Plan::default() });
    let good = loop_ssd(&format!("{TA:?}"));
    let e = run_error(d, "col1.ssp", &good, cols(&[("a", "T")]));
    assert_eq!(e, "the time series logs 'T', which is not an output of FirstOrderLag.fmu");
    let e = run_error(d, "col2.ssp", &good, cols(&[("c.input", "u")]));
    assert_eq!(e, "the time series logs inputs of 'c', which the system does not have");
    let e = run_error(d, "col3.ssp", &good, cols(&[("a", "steps")]));
    assert_eq!(e, "FirstOrderLag.fmu: 'steps' is a Integer, not a Real");
    let e = run_error(d, "col4.ssp", &good, cols(&[("x_ed", "x_ed[1]")]));
    assert_eq!(e, "column x_ed 'x_ed[1]' needs a reference");
    let e = run_error(d, "col5.ssp", &good, cols(&[("wat", "x")]));
    assert!(e.contains("column source 'wat'"), "{e}");
    // an SSP without the FMU its component names
    let e = System::load(&write_ssp(d, "nofmu.ssp", &good, false)).err().expect("loaded without an FMU");
    assert_eq!(e, "nofmu.ssp: component 'a': no resources/FirstOrderLag.fmu in the archive");
}

#[test]
fn the_cli_writes_a_csv_with_a_header_of_names() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_ssp(dir.path(), "lags.ssp", &loop_ssd(&format!("{TA:?}")), true);
    let out = dir.path().join("out");
    let exe = env!("CARGO_BIN_EXE_amfmu-master");
    let p = std::process::Command::new(exe)
        .args(["run", path.to_str().unwrap(), "--master", "jacobi", "--t-end", "0.2", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,a.y,b.e,b.ky");
    assert_eq!(lines.len(), 1 + 21);
    let last: Vec<f64> = lines[21].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(last[0], 0.2);
    assert_eq!(last[1].to_bits(), expected(Master::Jacobi)[20][1].to_bits());
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("result.json")).unwrap()).unwrap();
    assert_eq!(result["master"], "jacobi");
    assert_eq!(result["diverged"], false);
    // errors: a clear message and exit status 2, no panic
    for (args, want) in [
        (vec!["run", "missing.ssp"], "error: missing.ssp: "),
        (vec!["run", path.to_str().unwrap(), "--master", "euler"], "error: unknown master 'euler'"),
        (vec!["run", path.to_str().unwrap(), "--t-end", "x"], "error: --t-end x: not a number"),
        (vec!["walk"], "error: unknown command 'walk'"),
    ] {
        let p = std::process::Command::new(exe).args(&args).output().unwrap();
        assert_eq!(p.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&p.stderr);
        assert!(err.starts_with(want), "{args:?}: {err}");
    }
}
