//! Build script of both FMI 3.0 FMU cdylibs (`fmus/plant3`, `fmus/controller3`), for their
//! win64 binaries, as `fmus/build.rs` is for the 2.0 ones:
//! - hand the linker the module-definition file `fmus/fmi3-cs.def`, so the DLL exports
//!   exactly the 75 `fmi3*` functions of fmi3Functions.h (zig ignores the export list rustc
//!   passes and would otherwise export every symbol of the DLL);
//! - `/Brepro`: the COFF header carries a hash of the file instead of the link time, so the
//!   same source gives the same DLL.

fn main() {
    let def = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fmi3-cs.def");
    println!("cargo::rerun-if-changed={}", def.display());
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("windows") {
        println!("cargo::rustc-cdylib-link-arg={}", def.display());
        println!("cargo::rustc-cdylib-link-arg=-Wl,/Brepro");
    }
}
