//! The embedded font for figures. Plotters' default text path looks fonts up through
//! system libraries (fontconfig, freetype); with its `ab_glyph` feature it draws text
//! from a font registered in memory instead, so figures render the same on a bare CI
//! machine. The font is DejaVu Sans (`assets/fonts/DejaVuSans.ttf`, licence in
//! `assets/fonts/LICENSE-DejaVu.txt`), registered as the family "sans-serif".

use std::sync::Once;

use plotters::style::{register_font, FontStyle};

/// The family name figures ask for; [`ensure_registered`] maps it to DejaVu Sans.
pub const FAMILY: &str = "sans-serif";

/// The TTF bytes of DejaVu Sans.
pub static DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

static REGISTER: Once = Once::new();

/// Registers the embedded font as "sans-serif" (normal style, which plotters also falls
/// back to for bold and italic), once per process. Safe to call from many threads.
pub fn ensure_registered() {
    REGISTER.call_once(|| {
        // The bytes are a fixed, known-good TTF; failing to parse them is a build defect.
        if register_font(FAMILY, FontStyle::Normal, DEJAVU_SANS).is_err() {
            panic!("the embedded DejaVuSans.ttf could not be parsed");
        }
    });
}
