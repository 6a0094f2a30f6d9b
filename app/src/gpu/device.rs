//! A wgpu device found without a window: the software rasterizer first for
//! tests and benchmarks (what the snapshot references are drawn on), a
//! hardware adapter first for work.

use std::sync::Arc;

use eframe::egui_wgpu::{self, wgpu};

/// Which adapter to take when there are several.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Preference {
    /// A software rasterizer (Mesa's lavapipe), as the snapshots are drawn.
    Software,
    /// A discrete GPU, then an integrated, a virtual one, a software one last.
    Hardware,
}

impl Preference {
    /// How early an adapter of `kind` is taken (lower first).
    fn rank(self, kind: wgpu::DeviceType) -> u8 {
        let hardware = match kind {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu | wgpu::DeviceType::Other => 2,
            wgpu::DeviceType::Cpu => 3,
        };
        match self {
            Preference::Hardware => hardware,
            Preference::Software => (hardware + 1) % 4,
        }
    }
}

/// A wgpu device for offscreen rendering, the adapter chosen by
/// `preference` (Vulkan, Metal, DX12 before OpenGL of the same kind); `Err`
/// when no adapter exists or the driver fails (its panic contained).
pub fn open(preference: Preference) -> Result<egui_wgpu::RenderState, String> {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup
        .instance_descriptor
        .backends
        .remove(wgpu::Backends::BROWSER_WEBGPU);
    setup.native_adapter_selector = Some(Arc::new(move |adapters, _surface| {
        let backend = |b: wgpu::Backend| u8::from(b == wgpu::Backend::Gl);
        adapters
            .iter()
            .min_by_key(|a| {
                let info = a.get_info();
                (preference.rank(info.device_type), backend(info.backend))
            })
            .cloned()
            .ok_or_else(|| "no wgpu adapter is available".to_owned())
    }));
    let setup = egui_wgpu::WgpuSetup::CreateNew(setup);
    // Nothing is shared across the boundary: the setup is moved in and dropped.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || {
        let instance = pollster::block_on(setup.new_instance());
        pollster::block_on(egui_wgpu::RenderState::create(
            &egui_wgpu::WgpuConfiguration {
                wgpu_setup: setup,
                ..Default::default()
            },
            &instance,
            None,
            egui_wgpu::RendererOptions::default(),
        ))
        .map_err(|e| format!("no usable wgpu adapter: {e}"))
    }))
    .unwrap_or_else(|_| Err("the wgpu driver failed while starting".to_owned()))
}

/// The adapter of `state` in words, e.g. "llvmpipe (LLVM 19.1.7, 256 bits),
/// Vulkan, a software rasterizer".
pub fn describe(state: &egui_wgpu::RenderState) -> String {
    let info = state.adapter.get_info();
    let kind = match info.device_type {
        wgpu::DeviceType::DiscreteGpu => "a discrete GPU",
        wgpu::DeviceType::IntegratedGpu => "an integrated GPU",
        wgpu::DeviceType::VirtualGpu => "a virtual GPU",
        wgpu::DeviceType::Cpu => "a software rasterizer",
        wgpu::DeviceType::Other => "an adapter of unknown kind",
    };
    format!("{}, {:?}, {kind}", info.name, info.backend)
}

/// Whether `state`'s adapter is a software rasterizer (running on the CPU).
pub fn is_software(state: &egui_wgpu::RenderState) -> bool {
    state.adapter.get_info().device_type == wgpu::DeviceType::Cpu
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_preference_takes_its_kind_of_adapter_first() {
        use wgpu::DeviceType::*;
        let kinds = [Cpu, Other, VirtualGpu, IntegratedGpu, DiscreteGpu];
        let first = |p: Preference| kinds.into_iter().min_by_key(|&k| p.rank(k));
        assert_eq!(first(Preference::Hardware), Some(DiscreteGpu));
        assert_eq!(first(Preference::Software), Some(Cpu));
        // A software rasterizer is still taken when it is all there is.
        assert!(Preference::Hardware.rank(Cpu) > Preference::Hardware.rank(Other));
        assert!(Preference::Software.rank(DiscreteGpu) < Preference::Software.rank(Other));
    }
}
