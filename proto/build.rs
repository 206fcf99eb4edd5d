//! Compiles `trot/v1/trot.proto` with protox (pure Rust: no system `protoc`), generates the
//! tonic client and server code, and writes the encoded descriptor set for gRPC reflection.

use std::path::PathBuf;

const PROTO: &str = "trot/v1/trot.proto";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed={PROTO}");
    let mut compiler = protox::Compiler::new(["."])?;
    compiler.include_imports(true).include_source_info(true);
    compiler.open_files([PROTO])?;
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(
        out_dir.join("trot_descriptor.bin"),
        compiler.encode_file_descriptor_set(),
    )?;
    tonic_prost_build::configure().compile_fds(compiler.file_descriptor_set())?;
    Ok(())
}
