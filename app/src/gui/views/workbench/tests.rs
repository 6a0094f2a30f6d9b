//! The workbench driven through its widgets: load a profile, change the term
//! count and see the residual change, export, and read the export back.

use eframe::egui::accesskit::Role;
use egui_kittest::kittest::{NodeT as _, Queryable as _};
use gyrolens_core::lens::Model;
use gyrolens_core::lens::diff::{Frames, projection_diff};
use gyrolens_core::profile::LensProfile;

use crate::gui::state::document::Source;
use crate::gui::state::settings::{Mode, Settings};
use crate::gui::tests::{app, workspace_file};

fn workbench_settings() -> Settings {
    Settings {
        mode: Mode::Workbench,
        ..Settings::default()
    }
}

fn temp(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("gyrolens-workbench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Where the workbench's lens came from.
fn source_origin(
    h: &egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>,
) -> Option<String> {
    h.state()
        .workbench
        .source
        .as_ref()
        .map(|s| s.origin.clone())
}

/// The worst residual the fit label shows, px.
fn shown_worst(h: &egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>) -> f64 {
    let label = h.get_by_label_contains("GenericPolynomial: worst");
    let text = label.accesskit_node().value().unwrap_or_default();
    let after = text
        .split("worst ")
        .nth(1)
        .unwrap_or_else(|| panic!("no worst residual in {text:?} ({label:?})"));
    after
        .split(' ')
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("unreadable label {text:?}"))
}

#[test]
fn loading_an_empty_path_asks_for_one() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("Load profile").click();
    h.run_steps(2);
    h.get_by_label("type the path of a lens profile (.json), or Browse…");
    assert!(h.state().workbench.source.is_none());
}

#[test]
fn a_profile_is_refit_as_the_terms_change_and_exported() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label_contains("Load a lens on the left");
    h.state_mut().workbench.profile_entry = workspace_file("assets/demo_lens.json")
        .display()
        .to_string();
    h.get_by_label("Load profile").click();
    h.run_steps(3);
    assert_eq!(source_origin(&h).as_deref(), Some("demo_lens.json"));
    h.get_by_label_contains("demo_lens.json · OpenCVFisheye");

    // Auto first: the fewest terms within 0.05 px; leaving auto keeps that count.
    let auto = h.state().workbench.fit().unwrap().coefficients.len();
    assert!(shown_worst(&h) <= 0.05);
    h.get_by_label("auto terms").click();
    h.run_steps(3);
    assert_eq!(h.state().workbench.terms, auto);
    h.get_by_role_and_label(Role::Slider, "terms")
        .set_value_accesskit(2.0);
    h.run_steps(3);
    let two = shown_worst(&h);
    assert_eq!(h.state().workbench.fit().unwrap().coefficients.len(), 2);
    h.get_by_role_and_label(Role::Slider, "terms")
        .set_value_accesskit(6.0);
    h.run_steps(3);
    let six = shown_worst(&h);
    assert_eq!(h.state().workbench.fit().unwrap().coefficients.len(), 6);
    assert!(
        six < two / 10.0,
        "six terms ({six} px) are not far better than two ({two} px)"
    );
    assert!(h.state().workbench.refit_ms.is_some());

    let out = temp("exported.json");
    let _ = std::fs::remove_file(&out);
    h.state_mut().workbench.export_entry = out.display().to_string();
    h.get_by_label("Export profile").click_accesskit();
    h.run_steps(2);
    h.get_by_label_contains("wrote");
    let text = std::fs::read_to_string(&out).expect("the export was written");
    let profile = LensProfile::from_json(&text).expect("the export is a readable profile");
    let lens = profile.lens().expect("with a lens");
    let fit = h.state().workbench.fit().unwrap();
    let Model::Generic(g) = &lens.model else {
        panic!("exported {}", lens.model.projection().name())
    };
    assert_eq!(
        g.c, fit.coefficients,
        "the coefficients survive the JSON round trip"
    );
    // The exported lens projects as the source does, to within the fit's residual.
    let source = &h.state().workbench.source.as_ref().unwrap().lens;
    let d = projection_diff(source, &lens, 32, 18, Frames::AsFitted);
    assert!(
        d.worst_px <= fit.worst_px + 1e-6,
        "{} vs {}",
        d.worst_px,
        fit.worst_px
    );
    // Other fields of the profile are kept.
    assert_eq!(
        profile.lens_model.as_deref(),
        Some("Synthetic 2.8 mm fisheye")
    );
}

#[test]
fn the_clip_lens_loads_and_auto_terms_meet_the_tolerance() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("From the clip at this frame").click();
    h.run_steps(3);
    assert!(h.state().workbench.auto_terms, "auto is the default");
    let fit = h.state().workbench.fit().expect("a fit").clone();
    assert!(fit.met_tolerance && fit.worst_px <= 0.05, "{fit:?}");
    h.get_by_label_contains("terms tried (worst px)");
    // Compared with its own fit the lens differs by at most the residual.
    h.get_by_label_contains("projection difference over the frame");
}

/// A folder with the demo lens and two edited copies (another brand and
/// size, a higher RMS; no RMS at all).
fn library_folder() -> std::path::PathBuf {
    let dir = temp("library");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let demo = std::fs::read_to_string(workspace_file("assets/demo_lens.json")).unwrap();
    std::fs::write(dir.join("demo.json"), &demo).unwrap();
    let mut other: serde_json::Value = serde_json::from_str(&demo).unwrap();
    other["camera_brand"] = "Acme".into();
    other["calib_dimension"] = serde_json::json!({"w": 1280, "h": 720});
    other["fisheye_params"]["RMS_error"] = 0.9.into();
    std::fs::write(dir.join("acme.json"), other.to_string()).unwrap();
    other["camera_brand"] = "Zeta".into();
    other["fisheye_params"]
        .as_object_mut()
        .unwrap()
        .remove("RMS_error");
    std::fs::write(dir.join("zeta.json"), other.to_string()).unwrap();
    dir
}

/// The brands of the library table's rows, top to bottom.
fn row_brands(h: &egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>) -> Vec<String> {
    let mut rows: Vec<(f32, String)> = ["Acme", "gyrolens", "Zeta"]
        .iter()
        .map(|b| (h.get_by_label(b).rect().top(), (*b).to_owned()))
        .collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    rows.into_iter().map(|(_, b)| b).collect()
}

/// Types `dir` in the library's box, clicks Scan and waits for the scan.
fn scan_by_hand(
    h: &mut egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>,
    dir: &std::path::Path,
) {
    h.state_mut().workbench.library.folder_entry = dir.display().to_string();
    h.get_by_label("Scan").click();
    h.run_steps(1);
    h.state_mut().workbench.library.wait();
    h.run_steps(2);
}

#[test]
fn a_folder_of_profiles_is_a_sortable_table_whose_rows_load_or_compare() {
    let dir = library_folder();
    let mut h = app(Source::Demo, workbench_settings());
    scan_by_hand(&mut h, &dir);
    // The scan opens the Library tab, the rows in brand order.
    assert!(h.state().workbench.library.showing);
    h.get_by_label_contains("3 of 3 profiles match");
    assert_eq!(row_brands(&h), ["Acme", "gyrolens", "Zeta"]);
    // By RMS: the smallest first, the profile without one last either way.
    h.get_by_label("RMS px").click();
    h.run_steps(2);
    assert_eq!(row_brands(&h), ["gyrolens", "Acme", "Zeta"]);
    h.get_by_label("RMS px (asc)").click();
    h.run_steps(2);
    assert_eq!(row_brands(&h), ["Acme", "gyrolens", "Zeta"]);
    h.get_by_label("resolution").click();
    h.run_steps(2);
    // 640×360 before 1280×720 (ties in brand order).
    assert_eq!(row_brands(&h), ["gyrolens", "Acme", "Zeta"]);
    assert_eq!(h.query_all_by_label("1280×720").count(), 2);
    // A row selected shows its r(θ) and can become the comparison's second lens.
    h.get_by_label("Acme").click();
    h.run_steps(2);
    h.get_by_label_contains(
        "r(θ): image radius (px) against angle from the axis (°), to the frame's corner",
    );
    h.get_by_label("Compare with the lens").click();
    h.run_steps(2);
    assert!(!h.state().workbench.library.showing, "back to the lens");
    let second = h
        .state()
        .workbench
        .compare_lens
        .as_ref()
        .map(|l| l.origin.clone());
    assert_eq!(second.as_deref(), Some("acme.json"));
    // ...or the lens worked on.
    h.get_by_label("Library").click();
    h.run_steps(2);
    h.state_mut().workbench.library.search = "zeta".into();
    h.run_steps(2);
    h.get_by_label_contains("1 of 3 profiles match");
    h.get_by_label("Zeta").click();
    h.run_steps(2);
    h.get_by_label("Work on this lens").click();
    h.run_steps(2);
    assert_eq!(source_origin(&h).as_deref(), Some("zeta.json"));
}

#[test]
fn typed_coefficients_make_a_lens_and_bad_ones_say_why() {
    let mut h = app(Source::Demo, workbench_settings());
    h.state_mut().workbench.typed.coefficients = "0.1, oops".into();
    h.get_by_label("Use typed lens").click();
    h.run_steps(2);
    h.get_by_label_contains("\"oops\" is not a number");
    h.state_mut().workbench.typed.coefficients = "0.02 0 0 0".into();
    h.get_by_label("Use typed lens").click();
    h.run_steps(2);
    h.get_by_label_contains("typed · OpenCVFisheye");
    // θ(1 − 0.3θ²) peaks at θ = 1/√0.9 (60.40°), r = 0.7027: short of the
    // corner of a 1920×1080 frame at fx 1000 (r = 1.1014).
    h.state_mut().workbench.typed.coefficients = "-0.3 0 0 0".into();
    h.get_by_label("Use typed lens").click();
    h.run_steps(3);
    h.get_by_label_contains("the source lens itself stops increasing at θ = 60.40° (r = 0.7027)");
}

#[test]
fn a_loaded_polynomial_off_unit_c0_is_checked_and_fixed_beside_its_fit() {
    let mut h = app(Source::Demo, workbench_settings());
    h.state_mut().workbench.typed.model = "generic_polynomial".into();
    h.state_mut().workbench.typed.coefficients = "1.1 0.01 -0.02 0.001".into();
    h.get_by_label("Use typed lens").click();
    h.run_steps(3);
    // The fit's c₀ is 1 by construction; the loaded lens's is not.
    assert!(h.state().workbench.fit().is_some());
    h.get_by_label_contains("the lens: c0 = 1.100000");
    h.get_by_label_contains("the fit: c0 = 1.000000");
    h.get_by_label("Apply the fix to the lens").click();
    h.run_steps(3);
    let source = h.state().workbench.source.as_ref().unwrap();
    let Model::Generic(g) = &source.lens.model else {
        panic!("the fix changed the model: {:?}", source.lens.model);
    };
    assert!((g.c[0] - 1.0).abs() < 1e-12, "c0 after the fix: {}", g.c[0]);
    assert!(
        (source.lens.k.fx - 1100.0).abs() < 1e-9,
        "fx {}",
        source.lens.k.fx
    );
    assert!(source.origin.ends_with("(normalized)"));
    h.get_by_label_contains("the lens: c0 = 1.000000");
}

#[test]
fn a_second_profile_is_compared_with_the_lens() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("From the clip at this frame").click();
    h.run_steps(2);
    h.get_by_label("a profile").click();
    h.run_steps(2);
    h.state_mut().workbench.compare_entry = "/no/such/profile.json".into();
    h.get_by_label("Load second").click();
    h.run_steps(2);
    h.get_by_label_contains("/no/such/profile.json:");
    // The clip's own lens as a profile: the same projection, so no difference.
    h.state_mut().workbench.compare_entry = workspace_file("assets/demo_lens.json")
        .display()
        .to_string();
    h.get_by_label("Load second").click();
    h.run_steps(2);
    h.get_by_label_contains("second lens: demo_lens.json");
    let text = h
        .get_by_label_contains("projection difference over the frame")
        .accesskit_node()
        .value()
        .unwrap_or_default();
    assert!(text.contains("worst 0.0000 px"), "{text}");
}

#[test]
fn an_export_warns_takes_a_focal_length_and_gets_its_own_identifier() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("Use typed lens").click();
    h.run_steps(3);
    // A typed lens has no focal length: the export says so before it is written.
    h.get_by_label_contains(
        "warning: the profile has no focal length: type it in the focal length field",
    );
    h.get_by_role_and_label(Role::TextInput, "focal length, mm")
        .focus();
    h.run_steps(1);
    h.get_by_role_and_label(Role::TextInput, "focal length, mm")
        .type_text("abc");
    h.run_steps(2);
    h.get_by_label_contains("focal length: \"abc\" is not a length in mm above 0");
    h.state_mut().workbench.export_focal_mm = "2.8 mm".into();
    h.run_steps(2);
    assert_eq!(
        h.query_all_by_label_contains("has no focal length").count(),
        0
    );
    h.state_mut().workbench.export_identifier = "my-lens-v2".into();
    let out = temp("focal.json");
    let _ = std::fs::remove_file(&out);
    h.state_mut().workbench.export_entry = out.display().to_string();
    h.get_by_label("Export profile").click_accesskit();
    h.run_steps(2);
    let outcome = h.state().workbench.export_outcome.clone();
    assert!(
        outcome
            .as_deref()
            .is_some_and(|o| o.contains("identifier my-lens-v2")),
        "{outcome:?}"
    );
    let profile = LensProfile::from_json(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(profile.focal_length, Some(Some(2.8)));
    assert_eq!(profile.identifier.as_deref(), Some("my-lens-v2"));

    // A refit profile gets an identifier of its own; typing the source's back warns.
    h.state_mut().workbench.export_identifier.clear();
    h.state_mut().workbench.export_focal_mm.clear();
    h.state_mut()
        .workbench
        .load_profile(&workspace_file("assets/demo_lens.json"));
    h.run_steps(3);
    let source_id = h
        .state()
        .workbench
        .source
        .as_ref()
        .unwrap()
        .profile
        .as_ref()
        .unwrap()
        .identifier
        .clone()
        .unwrap();
    let planned = h.state().workbench.export_plan().unwrap().profile;
    assert_ne!(planned.identifier.as_deref(), Some(source_id.as_str()));
    h.state_mut().workbench.export_identifier = source_id;
    h.run_steps(2);
    h.get_by_label_contains("warning: the identifier is the source profile's");
}

#[test]
fn the_comparison_map_has_pixel_axes_a_colour_bar_and_reads_under_the_pointer() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("From the clip at this frame").click();
    h.run_steps(2);
    // Two terms leave a difference that varies over the frame.
    h.state_mut().workbench.auto_terms = false;
    h.state_mut().workbench.terms = 2;
    h.run_steps(3);
    let summary = h
        .get_by_label_contains("projection difference over the frame")
        .accesskit_node()
        .value()
        .unwrap_or_default();
    assert!(
        summary.contains("median") && summary.contains("95th percentile"),
        "{summary}"
    );
    h.get_by_label_contains("px of difference (").scroll_to_me();
    h.run_steps(3);
    let bar = h.get_by_label_contains("px of difference (").rect();
    // The map sits right above its colour bar: hover its middle.
    let over = eframe::egui::pos2(bar.left() + 150.0, bar.top() - 60.0);
    h.hover_at(over);
    // Still past the tooltip delay, which the scroll restarted.
    h.run_steps(45);
    let text = h
        .get_by_label_contains(") px: ")
        .accesskit_node()
        .value()
        .unwrap_or_default();
    let value: f64 = text
        .split("px: ")
        .nth(1)
        .and_then(|v| v.trim_end_matches(" px").parse().ok())
        .unwrap_or_else(|| panic!("no value in {text:?}"));
    let worst = h.state().workbench.fit().unwrap().worst_px;
    assert!(
        value > 0.0 && value <= worst * 1.01,
        "{value} vs worst {worst}"
    );
}

#[test]
fn a_profile_is_not_exported_over_itself() {
    let source = temp("own.json");
    std::fs::copy(workspace_file("assets/demo_lens.json"), &source).unwrap();
    let before = std::fs::read(&source).unwrap();
    let mut h = app(Source::Demo, workbench_settings());
    h.state_mut().workbench.load_profile(&source);
    h.run_steps(3);
    h.state_mut().workbench.export(&source);
    let outcome = h
        .state()
        .workbench
        .export_outcome
        .clone()
        .unwrap_or_default();
    assert!(outcome.contains("is an input"), "{outcome}");
    assert_eq!(std::fs::read(&source).unwrap(), before);
}

#[test]
fn a_refit_over_its_tolerance_is_refused_as_the_cli_refuses_it_unless_forced() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("From the clip at this frame").click();
    h.run_steps(2);
    // One term misses the 0.05 px tolerance by far (about 18 px on the demo).
    h.state_mut().workbench.auto_terms = false;
    h.state_mut().workbench.terms = 1;
    h.run_steps(3);
    let worst = h.state().workbench.fit().unwrap().worst_px;
    assert!(worst > 1.0, "{worst}");
    h.get_by_label_contains("refused: the refit into GenericPolynomial has its worst residual");
    let out = temp("one-term.json");
    let _ = std::fs::remove_file(&out);
    h.state_mut().workbench.export_entry = out.display().to_string();
    h.get_by_label("Export profile").click_accesskit();
    h.run_steps(2);
    let outcome = h
        .state()
        .workbench
        .export_outcome
        .clone()
        .unwrap_or_default();
    assert!(outcome.starts_with("not exported:"), "{outcome}");
    assert!(!out.exists(), "a refused refit was written");
    h.get_by_label("write it anyway").click_accesskit();
    h.run_steps(1);
    h.get_by_label("Export profile").click_accesskit();
    h.run_steps(2);
    assert!(out.exists(), "{:?}", h.state().workbench.export_outcome);
}

#[test]
fn refits_of_other_terms_are_other_profiles_dated_today_and_an_old_outcome_goes() {
    let mut h = app(Source::Demo, workbench_settings());
    h.get_by_label("From the clip at this frame").click();
    h.run_steps(2);
    h.state_mut().workbench.auto_terms = false;
    let planned = |h: &mut egui_kittest::Harness<'static, crate::gui::app::GyrolensApp>,
                   terms: usize| {
        h.state_mut().workbench.terms = terms;
        h.run_steps(3);
        h.state().workbench.export_plan().unwrap().profile
    };
    let (one, four) = (planned(&mut h, 1), planned(&mut h, 4));
    assert_ne!(one.identifier, four.identifier);
    assert!(
        four.identifier
            .as_deref()
            .is_some_and(|i| i.ends_with("-4")),
        "{:?}",
        four.identifier
    );
    assert_eq!(
        four.date.as_deref(),
        Some(gyrolens_core::profile::today().as_str())
    );
    let out = temp("four-terms.json");
    let _ = std::fs::remove_file(&out);
    h.state_mut().workbench.export_entry = out.display().to_string();
    h.get_by_label("Export profile").click_accesskit();
    h.run_steps(2);
    h.get_by_label_contains("wrote ");
    // Another fit: the line about the profile written before is gone.
    h.state_mut().workbench.terms = 5;
    h.run_steps(3);
    assert_eq!(h.query_all_by_label_contains("wrote ").count(), 0);
    let _ = std::fs::remove_file(&out);
}

#[test]
fn a_library_of_more_rows_than_a_page_is_paged_through() {
    // 1,050 copies of the demo's profile: three pages of 500.
    let dir = temp("paged-library");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let profile = std::fs::read(workspace_file("assets/demo_lens.json")).unwrap();
    for i in 0..1050 {
        std::fs::write(dir.join(format!("p{i:04}.json")), &profile).unwrap();
    }
    let mut h = app(Source::Demo, workbench_settings());
    scan_by_hand(&mut h, &dir);
    h.get_by_label_contains("1050 of 1050 profiles match");
    h.get_by_label_contains("rows 1–500 (page 1 of 3)");
    h.get_by_label("next ▶").click();
    h.run_steps(2);
    h.get_by_label("next ▶").click();
    h.run_steps(2);
    h.get_by_label_contains("rows 1001–1050 (page 3 of 3)");
    std::fs::remove_dir_all(&dir).unwrap();
}
