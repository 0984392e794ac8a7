//! The platforms the packager builds and where their binaries go in the FMU.

use fmu_packager::{Platform, Platforms};
use std::io::Read;

#[test]
fn platform_names_and_binary_paths_follow_fmi_2() {
    assert_eq!(Platform::Linux64.binary_path("X"), "binaries/linux64/X.so");
    assert_eq!(Platform::Win64.binary_path("X"), "binaries/win64/X.dll");
    for p in Platform::ALL {
        assert_eq!(Platform::from_name(p.name()), Some(p));
    }
    assert_eq!(Platform::from_name("win32"), None);
}

#[test]
fn linux64_is_always_built_and_unknown_platforms_are_refused() {
    assert_eq!(Platforms::from_list("linux64").unwrap().list(), vec![Platform::Linux64]);
    assert_eq!(Platforms::from_list("").unwrap().list(), vec![Platform::Linux64]);
    let e = Platforms::from_list("linux64,darwin64").unwrap_err();
    assert!(e.contains("unknown platform 'darwin64'"), "{e}");
    // win64 explicitly: built when the toolchain is here, else an error that says how to get it
    match Platforms::from_list("win64") {
        Ok(p) => assert_eq!(p.list(), vec![Platform::Linux64, Platform::Win64]),
        Err(e) => assert!(e.contains("AMFMU_WIN64=1 source tools/setup.sh"), "{e}"),
    }
}

#[test]
fn the_fmu_carries_one_binary_per_platform_and_one_model_description() {
    let platforms = Platforms::from_env().unwrap();
    let spec = fmu_packager::spec("FirstOrderLag").unwrap();
    let p = fmu_packager::package_for(spec, None, &platforms).unwrap();
    let mut z = zip::ZipArchive::new(std::fs::File::open(&p.path).unwrap()).unwrap();
    let names: Vec<String> = (0..z.len()).map(|i| z.by_index(i).unwrap().name().unwrap().to_string()).collect();
    let mut binaries: Vec<String> = names.iter().filter(|n| n.starts_with("binaries/")).cloned().collect();
    binaries.sort();
    let want: Vec<String> = platforms.list().iter().map(|pl| pl.binary_path("FirstOrderLag")).collect();
    assert_eq!(binaries, want);
    assert_eq!(p.binaries.iter().map(|(pl, _)| *pl).collect::<Vec<_>>(), platforms.list());
    assert_eq!(names.iter().filter(|n| n.ends_with("modelDescription.xml")).count(), 1);
    let mut html = String::new();
    z.by_name("documentation/index.html").unwrap().read_to_string(&mut html).unwrap();
    for b in &want {
        assert!(html.contains(b.as_str()), "documentation lists {b}");
    }
    if platforms.win64.is_some() {
        // a PE image (MZ), stripped of its symbol table
        let mut dll = Vec::new();
        z.by_name("binaries/win64/FirstOrderLag.dll").unwrap().read_to_end(&mut dll).unwrap();
        assert_eq!(&dll[..2], b"MZ");
        let pe = u32::from_le_bytes(dll[0x3c..0x40].try_into().unwrap()) as usize;
        assert_eq!(&dll[pe..pe + 4], b"PE\0\0");
        let symbols = u32::from_le_bytes(dll[pe + 12..pe + 16].try_into().unwrap());
        assert_eq!(symbols, 0, "COFF symbol table pointer: the DLL is stripped");
    }
}
