//! Generates the Rust types of `proto/gyroflow.proto` with prost, and their
//! proto3-canonical-JSON serde impls with pbjson. Pure Rust: no `protoc`.

use std::path::PathBuf;

use prost::Message as _;
use sha2::Digest as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let proto_file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../proto/gyroflow.proto");
    println!("cargo:rerun-if-changed={}", proto_file.display());
    let out_dir = PathBuf::from(std::env::var("OUT_DIR")?);

    // The schema declares no `package`, and pbjson needs one to name its types.
    // A package only scopes type names (nothing changes on the wire), so compile a
    // copy that adds one right after the `syntax` line, leaving proto/ verbatim.
    let schema = std::fs::read_to_string(&proto_file)?;
    let digest = sha2::Sha256::digest(schema.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    println!("cargo:rustc-env=GYROLENS_SCHEMA_SHA256={hex}");
    let (syntax_line, rest) = schema
        .split_once('\n')
        .ok_or("gyroflow.proto has no syntax line")?;
    let packaged_dir = out_dir.join("proto");
    std::fs::create_dir_all(&packaged_dir)?;
    std::fs::write(
        packaged_dir.join("gyroflow.proto"),
        format!("{syntax_line}\npackage gyroflow;\n{rest}"),
    )?;

    let descriptors = protox::compile(["gyroflow.proto"], [&packaged_dir])?;
    let descriptor_bytes = descriptors.encode_to_vec();
    prost_build::Config::new().compile_fds(descriptors)?;
    pbjson_build::Builder::new()
        .out_dir(&out_dir)
        .register_descriptors(&descriptor_bytes)?
        .build(&[".gyroflow"])?;
    Ok(())
}
