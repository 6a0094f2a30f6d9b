//! Generates the Rust types of `proto/gyroflow.proto` with prost, and their
//! proto3-canonical-JSON serde impls with pbjson. Pure Rust: no `protoc`.

use std::path::PathBuf;

use heck::{ToSnakeCase as _, ToUpperCamelCase as _};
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
    let (mut floats, mut enums) = (Vec::new(), Vec::new());
    for file in &descriptors.file {
        for message in &file.message_type {
            float_fields(message, "", &mut floats);
            nested_enums(message, "", &mut enums);
        }
    }
    prost_build::Config::new().compile_fds(descriptors)?;
    pbjson_build::Builder::new()
        .out_dir(&out_dir)
        .register_descriptors(&descriptor_bytes)?
        .build(&[".gyroflow"])?;
    let serde_file = out_dir.join("gyroflow.serde.rs");
    let generated = std::fs::read_to_string(&serde_file)?;
    let floats_written = non_finite_as_strings(&generated, &floats)?;
    std::fs::write(
        &serde_file,
        unknown_enums_as_numbers(&floats_written, &enums)?,
    )?;
    Ok(())
}

/// A float or double field: the Rust path of its message as pbjson names it
/// (`header::CameraMetadata`), its Rust name, and whether it is repeated
/// or optional.
struct FloatField {
    message: String,
    field: String,
    repeated: bool,
    optional: bool,
}

/// The float and double fields of `message` and of the messages nested in
/// it, `scope` the Rust module path of its parents (`header::`).
fn float_fields(message: &prost_types::DescriptorProto, scope: &str, out: &mut Vec<FloatField>) {
    // prost's names: `IMUData` is the type `ImuData` in the module `imu_data`.
    let name = message.name().to_upper_camel_case();
    for f in &message.field {
        // TYPE_DOUBLE = 1, TYPE_FLOAT = 2; LABEL_REPEATED = 3.
        if matches!(f.r#type, Some(1 | 2)) {
            out.push(FloatField {
                message: format!("{scope}{name}"),
                field: f.name().to_owned(),
                repeated: f.label == Some(3),
                optional: f.proto3_optional(),
            });
        }
    }
    let inner = format!("{scope}{}::", message.name().to_snake_case());
    for nested in &message.nested_type {
        float_fields(nested, &inner, out);
    }
}

/// The Rust paths (`header::clip_metadata::ReadoutDirection`) of the enums
/// declared in `message` and the messages nested in it.
fn nested_enums(message: &prost_types::DescriptorProto, scope: &str, out: &mut Vec<String>) {
    let inner = format!("{scope}{}::", message.name().to_snake_case());
    for e in &message.enum_type {
        out.push(format!("{inner}{}", e.name().to_upper_camel_case()));
    }
    for nested in &message.nested_type {
        nested_enums(nested, &inner, out);
    }
}

/// pbjson's enum fields with a value the schema does not name (a camera
/// newer than the schema, or a broken one) written as their number, as
/// proto3's JSON writes them, and such numbers read back, rather than an
/// export that stops at "Invalid variant". Every enum must be found.
fn unknown_enums_as_numbers(
    generated: &str,
    enums: &[String],
) -> Result<String, Box<dyn std::error::Error>> {
    let mut out = generated.to_owned();
    for e in enums {
        // Reading: a name, or any number.
        let (optional, required) = (
            format!("map_.next_value::<::std::option::Option<{e}>>()?.map(|x| x as i32)"),
            format!("map_.next_value::<{e}>()? as i32"),
        );
        let number = format!("crate::schema::json_enum::EnumNumber<{e}>");
        let read = out.matches(&optional).count() + out.matches(&required).count();
        out = out
            .replace(
                &optional,
                &format!("map_.next_value::<::std::option::Option<{number}>>()?.map(|x| x.0)"),
            )
            .replace(&required, &format!("map_.next_value::<{number}>()?.0"));
        // Writing: the name when there is one, else the number.
        let start = format!("let v = {e}::try_from(");
        let mut written = 0;
        while let Some(at) = out.find(&start) {
            let after = &out[at + start.len()..];
            let value = after
                .find(")\n")
                .map(|end| after[..end].to_owned())
                .ok_or("an enum's conversion without its end")?;
            let field_at = after
                .find("struct_ser.serialize_field(")
                .ok_or("an enum's conversion without its field")?;
            let field = &after[field_at..];
            let end = field.find(";").ok_or("an enum's field without its end")?;
            let name = field["struct_ser.serialize_field(".len()..]
                .split(',')
                .next()
                .unwrap_or_default()
                .to_owned();
            let replacement = format!(
                "match {e}::try_from({value}) {{\n                Ok(v) => struct_ser.serialize_field({name}, &v)?,\n                Err(_) => struct_ser.serialize_field({name}, &{value})?,\n            }}"
            );
            let span_end = at + start.len() + field_at + end + 1;
            out.replace_range(at..span_end, &replacement);
            written += 1;
        }
        if read == 0 || written == 0 {
            return Err(format!(
                "enum {e}: {read} readers and {written} writers found in pbjson's output"
            )
            .into());
        }
    }
    Ok(out)
}

/// pbjson's serializers with every float field written through
/// `crate::schema::json_float`, so that NaN and the infinities are written
/// as proto3's JSON writes them ("NaN", "Infinity", "-Infinity"), not as
/// `null` (which reads back as no value). pbjson's deserializers already
/// read them. Every field must be found, or the build fails.
fn non_finite_as_strings(
    generated: &str,
    floats: &[FloatField],
) -> Result<String, Box<dyn std::error::Error>> {
    let mut out = String::with_capacity(generated.len() + 4096);
    let marker = "impl serde::Serialize for ";
    let mut rest = generated;
    let mut found = vec![false; floats.len()];
    while let Some(at) = rest.find(marker) {
        out.push_str(&rest[..at]);
        let block_end = rest[at + marker.len()..]
            .find(marker)
            .map_or(rest.len(), |e| at + marker.len() + e);
        let mut block = rest[at..block_end].to_owned();
        let message = block[marker.len()..]
            .split(|c: char| c.is_whitespace() || c == '{')
            .next()
            .unwrap_or_default()
            .to_owned();
        for (k, f) in floats
            .iter()
            .enumerate()
            .filter(|(_, f)| f.message == message)
        {
            let (from, to) = if f.repeated {
                (
                    format!(", &self.{})?;", f.field),
                    format!(", &crate::schema::json_float::Floats(&self.{}))?;", f.field),
                )
            } else if f.optional {
                (
                    format!("if let Some(v) = self.{}.as_ref() {{\n", f.field),
                    format!(
                        "if let Some(v) = self.{}.as_ref().map(|v| crate::schema::json_float::Float(*v)) {{\n            let v = &v;\n",
                        f.field
                    ),
                )
            } else {
                (
                    format!(", &self.{})?;", f.field),
                    format!(", &crate::schema::json_float::Float(self.{}))?;", f.field),
                )
            };
            if !block.contains(&from) {
                return Err(format!(
                    "no serializer of {message}.{} found in pbjson's output",
                    f.field
                )
                .into());
            }
            block = block.replace(&from, &to);
            found[k] = true;
        }
        out.push_str(&block);
        rest = &rest[block_end..];
    }
    out.push_str(rest);
    let missing: Vec<String> = floats
        .iter()
        .zip(&found)
        .filter(|(_, f)| !**f)
        .map(|(f, _)| format!("{}.{}", f.message, f.field))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "no serializer found in pbjson's output for {}",
            missing.join(", ")
        )
        .into());
    }
    Ok(out)
}
