//! The master's loop allocates nothing per step: the allocations of a run (counted by this
//! test binary's global allocator: the master's, not the FMUs', which have their own) do not
//! grow with the number of steps.

use amfmu_master::{run, Master, Options, Plan, System};
use std::alloc::{GlobalAlloc, Layout, System as Heap};
use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { Heap.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { Heap.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { Heap.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

const SSD: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription"
  xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:osp="http://opensimulationplatform.com/SSP/OSPAnnotations"
  version="1.0" name="lags">
 <ssd:System name="S"><ssd:Elements>
  <ssd:Component name="a" source="resources/FirstOrderLag.fmu"/><ssd:Component name="b" source="resources/FirstOrderLag.fmu"/>
 </ssd:Elements><ssd:Connections>
  <ssd:Connection startElement="a" startConnector="y" endElement="b" endConnector="u"/>
  <ssd:Connection startElement="b" startConnector="e" endElement="a" endConnector="u"><ssc:LinearTransformation factor="0.5" offset="1"/></ssd:Connection>
 </ssd:Connections></ssd:System>
 <ssd:DefaultExperiment startTime="0" stopTime="1"><ssd:Annotations><ssc:Annotation type="com.opensimulationplatform">
  <osp:Algorithm><osp:FixedStepAlgorithm baseStepSize="0.001"/></osp:Algorithm></ssc:Annotation></ssd:Annotations></ssd:DefaultExperiment>
</ssd:SystemStructureDescription>"#;

#[test]
fn a_run_allocates_the_same_for_10_and_1000_steps() {
    let fmu = fmu_packager::package(fmu_packager::spec("FirstOrderLag").unwrap(), None).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("lags.ssp");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let opts = zip::write::SimpleFileOptions::default();
    z.start_file("SystemStructure.ssd", opts).unwrap();
    z.write_all(SSD.as_bytes()).unwrap();
    z.start_file("resources/FirstOrderLag.fmu", opts).unwrap();
    z.write_all(&std::fs::read(fmu).unwrap()).unwrap();
    z.finish().unwrap();
    let mut sys = System::load(&path).unwrap();
    let columns = [("t", "t"), ("a", "y"), ("a", "e"), ("b", "e"), ("a.input", "u")];
    let plan = Plan { columns: columns.iter().map(|(s, v)| (s.to_string(), v.to_string())).collect(), ..Plan::default() };
    for master in Master::ALL {
        let mut counts = Vec::new();
        for t_end in [0.01, 1.0] {
            sys.reset().unwrap();
            let before = ALLOCATIONS.load(Ordering::Relaxed);
            let o = run(&mut sys, &plan, &Options { master, t_end: Some(t_end), ..Options::default() }).unwrap();
            counts.push(ALLOCATIONS.load(Ordering::Relaxed) - before);
            assert!(!o.diverged && o.rows == (t_end * 1000.0) as usize + 1);
        }
        assert_eq!(counts[0], counts[1], "{master:?}: allocations for 10 and 1000 steps");
    }
}
