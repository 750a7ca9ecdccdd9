//! The FMU's GUID and FMI 3.0 instantiation token at build time: the GUID of the 2.0
//! modelDescription.xml and the token of the 3.0 one, both rendered from the
//! variable table and the model info of `decl.rs` — the same file the crate compiles, so
//! the constant cannot drift from the table — written to `$OUT_DIR/guid.rs` for
//! `lib.rs`'s `GUID` (and `fmi2Instantiate`, which then renders nothing), and the token to
//! `$OUT_DIR/token.rs` for `lib.rs`'s `TOKEN` (`fmi3InstantiateCoSimulation`).

#[path = "decl.rs"]
#[allow(dead_code)]
mod decl;

fn main() {
    println!("cargo::rerun-if-changed=decl.rs");
    let guid = csifoc_fmi2::description::guid_of(&decl::INFO, decl::ControllerVar::TABLE);
    let out = std::path::Path::new(&std::env::var_os("OUT_DIR").expect("cargo sets OUT_DIR")).join("guid.rs");
    std::fs::write(&out, format!("{guid:?}\n")).unwrap_or_else(|e| panic!("cannot write {}: {e}", out.display()));
    let token = csifoc_fmi3::description::token_of(&decl::INFO, decl::ControllerVar::TABLE);
    let out = out.with_file_name("token.rs");
    std::fs::write(&out, format!("{token:?}\n")).unwrap_or_else(|e| panic!("cannot write {}: {e}", out.display()));
}
