//! What every plot shares: an RGB canvas plotters draws on, the font its text is set in, and the
//! report's colours. The font is DejaVu Sans (assets/fonts), built into the binary, so that a
//! report draws the same on a machine without fonts, and plotters' system-font lookup (and the
//! C libraries under it) stays out of the build.

use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::sync::OnceLock;

/// What drawing on the canvas can fail with.
pub type DrawError = DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>;

const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

pub const WITHIN: RGBColor = RGBColor(60, 150, 80);
pub const RED: RGBColor = RGBColor(200, 60, 50);
pub const TOLERANCE: RGBColor = RGBColor(40, 60, 190);

pub fn grey() -> RGBColor {
    RGBColor(130, 130, 130)
}

/// A plot of a report of type `R`.
pub type Plot<R> = fn(&R) -> Result<RgbImage, PlotError>;

/// A plot that could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("the plots' font (assets/fonts/DejaVuSans.ttf, built in) is not a font ab_glyph reads")]
    Font,
    #[error("drawing a plot: {0}")]
    Draw(String),
}

impl From<DrawError> for PlotError {
    fn from(e: DrawError) -> Self {
        PlotError::Draw(e.to_string())
    }
}

/// Registers the font once per process; plotters looks it up by family name.
fn font_ready() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font("sans-serif", FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(PlotError::Font) }
}

/// A white canvas of `size` (width, height) pixels.
#[derive(Debug)]
pub struct Canvas {
    size: (u32, u32),
}

impl Canvas {
    pub fn new(size: (u32, u32)) -> Self {
        Canvas { size }
    }

    /// Runs `plot` on the canvas and returns what it drew.
    pub fn draw<F>(self, plot: F) -> Result<RgbImage, PlotError>
    where
        F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), DrawError>,
    {
        font_ready()?;
        let (w, h) = self.size;
        let mut pixels = vec![255u8; (w * h * 3) as usize];
        {
            let area = BitMapBackend::with_buffer(&mut pixels, (w, h)).into_drawing_area();
            area.fill(&WHITE)?;
            plot(&area)?;
            area.present()?;
        }
        RgbImage::from_raw(w, h, pixels)
            .ok_or_else(|| PlotError::Draw(format!("a {w}x{h} buffer of the wrong length")))
    }
}

/// A chart on `area` with `title` over it and room for the axes' labels.
pub fn titled<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: impl AsRef<str>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title.as_ref(), ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(56);
    builder
}

/// The series' labels, in the upper right corner over a light box.
pub fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .label_font(("sans-serif", 15))
        .draw()
}
