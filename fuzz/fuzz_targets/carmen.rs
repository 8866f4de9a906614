//! A whole CARMEN log as text (or anything else). Parsing may fail with a line-numbered error,
//! never panic, hang or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sitescan_core::io::CarmenLog;

fuzz_target!(|data: &[u8]| {
    match CarmenLog::parse(std::path::Path::new("fuzz.log"), data) {
        Ok(log) => {
            for s in &log.scans {
                let _ = s.scan.points();
            }
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
