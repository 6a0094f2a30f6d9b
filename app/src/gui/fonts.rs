//! A fallback for the characters egui's bundled fonts lack, the CJK in
//! camera and lens names (124 of the corpus's profiles): the first system
//! font of a known CJK family, found through fontdb and put after egui's own
//! fonts, so nothing is bundled and a machine without one shows boxes as before.

use std::sync::{Arc, OnceLock};

use eframe::egui;

/// CJK families looked for, in order: Linux's, then macOS's and Windows'.
const CJK_FAMILIES: [&str; 16] = [
    "Noto Sans CJK SC",
    "Noto Sans CJK JP",
    "Noto Sans CJK TC",
    "Noto Sans CJK KR",
    "Source Han Sans SC",
    "Source Han Sans",
    "WenQuanYi Micro Hei",
    "WenQuanYi Zen Hei",
    "Droid Sans Fallback",
    "AR PL UMing CN",
    "PingFang SC",
    "Hiragino Sans",
    "Microsoft YaHei",
    "Yu Gothic",
    "Malgun Gothic",
    "SimSun",
];

/// The system's CJK font (its family and data), looked for once a run.
fn cjk_font() -> Option<&'static (String, Arc<egui::FontData>)> {
    static FOUND: OnceLock<Option<(String, Arc<egui::FontData>)>> = OnceLock::new();
    FOUND
        .get_or_init(|| {
            let mut db = fontdb::Database::new();
            db.load_system_fonts();
            CJK_FAMILIES.iter().find_map(|name| {
                let query = fontdb::Query {
                    families: &[fontdb::Family::Name(name)],
                    ..fontdb::Query::default()
                };
                let id = db.query(&query)?;
                db.with_face_data(id, |data, index| {
                    let mut font = egui::FontData::from_owned(data.to_vec());
                    font.index = index;
                    ((*name).to_owned(), Arc::new(font))
                })
            })
        })
        .as_ref()
}

/// Adds the system's CJK font, if there is one, after egui's fonts in every
/// family; returns its family name.
pub fn install(ctx: &egui::Context) -> Option<&'static str> {
    let (name, font) = cjk_font()?;
    let mut fonts = egui::FontDefinitions::default();
    fonts.font_data.insert(name.clone(), Arc::clone(font));
    for family in [egui::FontFamily::Proportional, egui::FontFamily::Monospace] {
        fonts.families.entry(family).or_default().push(name.clone());
    }
    ctx.set_fonts(fonts);
    Some(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cjk_names_are_drawn_with_the_system_s_font_where_there_is_one() {
        let ctx = egui::Context::default();
        // One frame makes the fonts; a CJK lens name ("广角", wide angle).
        let text = "广角镜头";
        let has = |ctx: &egui::Context| {
            let mut output = ctx.run_ui(Default::default(), |_| {});
            output.textures_delta.clear();
            ctx.fonts_mut(|f| f.has_glyphs(&egui::FontId::proportional(14.0), text))
        };
        assert!(!has(&ctx), "egui's own fonts have CJK glyphs");
        match install(&ctx) {
            Some(name) => assert!(has(&ctx), "{name} installed, yet no glyphs"),
            None => eprintln!("no CJK font on this machine: the fallback is not tested here"),
        }
    }
}
