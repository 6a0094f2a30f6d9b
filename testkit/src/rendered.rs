//! Rendered clips with planted faults, for the optical tests: the render's
//! configuration and the clip of its telemetry alone (the frames are rendered
//! on demand by the test).

use gyrolens_core::clip::Clip;
use gyrolens_core::container::{SampleTiming, telemetry_only_mp4};
use gyrolens_core::render::RenderConfig;
use gyrolens_core::synth::faults::{Fault, Faults};
use gyrolens_core::synth::{SynthConfig, synthesize};

/// A `frames` long `size` render at the default frame rate with `faults`
/// (as `gyrolens render --fault` spells them) planted, seeded by `seed`,
/// its pictures carrying noise of σ = 1 level.
pub fn config(faults: &[&str], size: (u32, u32), frames: usize, seed: u64) -> RenderConfig {
    let faults = faults
        .iter()
        .map(|f| Fault::parse(f).unwrap_or_else(|e| panic!("fault {f}: {e}")))
        .collect();
    RenderConfig {
        synth: SynthConfig {
            frames,
            width: size.0,
            height: size.1,
            seed,
            faults: Faults::new(faults).expect("faults that go together"),
            ..SynthConfig::default()
        },
        noise_sigma: 1.0,
        ..RenderConfig::default()
    }
}

/// The clip of `config`'s telemetry alone, named `name`.
pub fn telemetry_clip(config: &RenderConfig, name: &str) -> Clip {
    let messages = synthesize(&config.synth);
    let bytes = telemetry_only_mp4(
        &messages,
        &SampleTiming::constant_rate(config.synth.fps, messages.len()),
    )
    .expect("a telemetry file");
    Clip::read(name, &bytes, &mut |_| {}).expect("the clip reads back")
}
