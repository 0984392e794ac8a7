//! `fmu-packager [ModelIdentifier ...]`: builds the named FMUs (default: all) into target/fmu/.

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("usage: fmu-packager [ModelIdentifier ...]\nknown:");
        for s in fmu_packager::FMUS {
            println!("  {} (crate {})", s.model_identifier, s.package);
        }
        return;
    }
    let specs: Vec<&fmu_packager::FmuSpec> = if args.is_empty() {
        fmu_packager::FMUS.iter().collect()
    } else {
        match args.iter().map(|a| fmu_packager::spec(a).ok_or(a)).collect::<Result<Vec<_>, _>>() {
            Ok(s) => s,
            Err(a) => {
                eprintln!("fmu-packager: unknown FMU '{a}' (try --help)");
                std::process::exit(2);
            }
        }
    };
    // generationDateAndTime: SOURCE_DATE_EPOCH for reproducible archives, else now
    let secs = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.parse::<i64>().ok())
        .unwrap_or_else(|| std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0));
    let date = Some(rfc3339(secs));
    for s in specs {
        match fmu_packager::package(s, date.as_deref()) {
            Ok(p) => println!("{}", p.display()),
            Err(e) => {
                eprintln!("fmu-packager: {}: {e}", s.model_identifier);
                std::process::exit(1);
            }
        }
    }
}

/// Seconds since the epoch as `YYYY-MM-DDThh:mm:ssZ` (civil-from-days, proleptic Gregorian).
fn rfc3339(secs: i64) -> String {
    let days = secs.div_euclid(86400);
    let rem = secs.rem_euclid(86400);
    let z = days + 719468;
    let era = z.div_euclid(146097);
    let doe = z - era * 146097;
    let yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}
