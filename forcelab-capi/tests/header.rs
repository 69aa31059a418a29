//! The checked-in header is what cbindgen makes of src/lib.rs today: a C API change without a
//! regenerated header fails here. `UPDATE_HEADER=1 cargo test -p forcelab-capi --test header`
//! rewrites it.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::Path;

#[test]
fn the_checked_in_header_is_current() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(dir.join("cbindgen.toml")).unwrap();
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("cbindgen reads src/lib.rs")
        .write(&mut generated);
    let generated = String::from_utf8(generated).unwrap();
    let path = dir.join("include/forcelab_control.h");
    if std::env::var_os("UPDATE_HEADER").is_some() {
        std::fs::write(&path, &generated).unwrap();
    }
    let checked_in = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        checked_in == generated,
        "{} is stale: run UPDATE_HEADER=1 cargo test -p forcelab-capi --test header",
        path.display()
    );
    for f in [
        "fl_controller_new",
        "fl_controller_step",
        "fl_controller_reset",
        "fl_controller_free",
        "fl_status_message",
    ] {
        assert!(generated.contains(f), "{f} is missing from the header");
    }
}
