//! How a frame looks, for every renderer that draws one: the sky behind the leaves and each leaf's colours and
//! line widths. The offline rasterizer ([`render::raster`](crate::render::raster), tiny-skia) and the windowed
//! runtime's shader (`plugin::window`, WGSL) both take their colours and widths from here, so the two draw the same
//! picture; only the rasterization differs.

use super::mix;
use crate::scene::Rgb;

/// The ground colour the sky fades toward at the bottom of the picture.
pub const GROUND: Rgb = (120, 86, 60);

/// How far the bottom of the sky is moved from the canvas background toward [`GROUND`].
pub const GROUND_SHARE: f64 = 0.35;

/// The colour a leaf's tip is lightened toward (a warm highlight).
pub const TIP_LIGHT: Rgb = (255, 235, 170);

/// The sky: a vertical gradient, sRGB interpolated, from the canvas background at the top row to `bottom` at the
/// bottom row; `bottom` is also the haze far leaves fade into.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sky {
    /// The colour at the top of the picture (the canvas background).
    pub top: Rgb,
    /// The colour at the bottom of the picture, and the haze.
    pub bottom: Rgb,
}

impl Sky {
    /// The sky over a canvas of background `background`.
    pub fn new(background: Rgb) -> Self {
        Self {
            top: background,
            bottom: mix(background, GROUND, GROUND_SHARE),
        }
    }
}

/// `c` times `k` per channel, rounded (a darker shade for `k < 1`).
pub fn shade(c: Rgb, k: f64) -> Rgb {
    let s = |x: u8| (x as f64 * k).round().clamp(0.0, 255.0) as u8;
    (s(c.0), s(c.1), s(c.2))
}

/// How near a leaf of `scale` is, in (0, 1]: its scale over the largest scale of the leaves drawn with it (the
/// nearest leaf is 1).
pub fn nearness(scale: f64, max_scale: f64) -> f64 {
    scale / max_scale.max(1e-9)
}

/// The colours of one leaf: its blade's gradient from base to tip (sRGB interpolated, clamped beyond either end),
/// the edge, stalk, midrib and veins. All are drawn at the leaf's opacity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LeafLook {
    /// The side's colour hazed by distance: the blade's colour where it has no gradient (base and tip together).
    pub base: Rgb,
    /// The gradient's colour at the base of the midrib.
    pub gradient_base: Rgb,
    /// The gradient's colour at the tip of the midrib.
    pub gradient_tip: Rgb,
    /// The outline's stroke.
    pub edge: Rgb,
    /// The leafstalk.
    pub stalk: Rgb,
    /// The midrib.
    pub midrib: Rgb,
    /// The veins.
    pub vein: Rgb,
}

impl LeafLook {
    /// The look of a leaf showing the side colour `shade` (the frame layer's `LeafFrame::shade`) at `nearness`
    /// ([`nearness`]): far leaves fade toward `haze` (the [`Sky`]'s bottom), by up to 45%.
    pub fn new(side: Rgb, haze: Rgb, nearness: f64) -> Self {
        let base = mix(side, haze, 0.45 * (1.0 - nearness));
        Self {
            base,
            gradient_base: shade(base, 0.8),
            gradient_tip: mix(base, TIP_LIGHT, 0.25),
            edge: shade(base, 0.5),
            stalk: shade(base, 0.45),
            midrib: shade(base, 0.6),
            vein: shade(base, 0.68),
        }
    }
}

/// The line widths of one leaf, pixels: each a share of the leaf's size in pixels, with a floor so small leaves
/// keep visible lines.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeafLines {
    /// The outline's stroke (butt caps, round joins).
    pub edge: f32,
    /// The leafstalk (round caps and joins).
    pub stalk: f32,
    /// The midrib (round caps and joins).
    pub midrib: f32,
    /// Each vein (round caps and joins).
    pub vein: f32,
}

impl LeafLines {
    /// The widths for a leaf of `scale` drawn at `px_per_unit` pixels per scene unit (a unit-scale leaf's midrib
    /// is about one unit long, so the product is the leaf's size in pixels).
    pub fn new(px_per_unit: f64, scale: f64) -> Self {
        let px = (px_per_unit * scale).max(1.0) as f32;
        Self {
            edge: (0.012 * px).max(0.8),
            stalk: (0.03 * px).max(1.0),
            midrib: (0.018 * px).max(0.8),
            vein: (0.009 * px).max(0.5),
        }
    }
}
