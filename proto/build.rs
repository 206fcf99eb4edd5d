//! Compiles the protocol files with protox (pure Rust: no system `protoc`) and generates the
//! tonic client and server code: `trot/v1/trot.proto`, with the encoded descriptor set gRPC
//! reflection serves, and `externalscaler/externalscaler.proto`, KEDA's external scaler
//! interface. Each is compiled on its own, so that reflection on the coordinator's main port
//! lists only the services served there.

use std::path::{Path, PathBuf};

const TROT: &str = "trot/v1/trot.proto";
const EXTERNAL_SCALER: &str = "externalscaler/externalscaler.proto";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);
    let trot = compile(TROT)?;
    std::fs::write(
        out_dir.join("trot_descriptor.bin"),
        trot.encode_file_descriptor_set(),
    )?;
    compile(EXTERNAL_SCALER)?;
    Ok(())
}

/// Compiles one file (with its imports) and generates its code.
fn compile(proto: &str) -> Result<protox::Compiler, Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed={proto}");
    let mut compiler = protox::Compiler::new(["."])?;
    compiler.include_imports(true).include_source_info(true);
    compiler.open_files([Path::new(proto)])?;
    // prost's codec with small per-stream buffers (src/codec.rs): the coordinator keeps one
    // stream per worker session.
    tonic_prost_build::configure()
        .codec_path("crate::codec::LeanCodec")
        .compile_fds(compiler.file_descriptor_set())?;
    Ok(compiler)
}
