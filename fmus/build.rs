//! Build script of both FMU cdylibs, for the win64 binaries (linked by zig through
//! cargo-zigbuild, see `src/packager/platform.rs`):
//! - hand the linker the module-definition file `fmus/fmi2-cs.def`, so the DLL exports
//!   exactly the 34 `fmi2*` functions (zig ignores the export list rustc passes as
//!   `-Wl,<file>.def` and would otherwise export every symbol of the DLL);
//! - `/Brepro`: the COFF header carries a hash of the file instead of the link time, so the
//!   same source gives the same DLL.

fn main() {
    let def = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fmi2-cs.def");
    println!("cargo::rerun-if-changed={}", def.display());
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("windows") {
        println!("cargo::rustc-cdylib-link-arg={}", def.display());
        println!("cargo::rustc-cdylib-link-arg=-Wl,/Brepro");
    }
}
