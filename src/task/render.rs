//! A small software rasteriser for `render_mode="rgb_array"`: walls, centre line, agents,
//! links and placeholders, in a view that follows the formation.

use crate::sim::geometry::Vec2;
use crate::task::env::GalleryEnv;

type Rgb = [u8; 3];
const BACKGROUND: Rgb = [250, 250, 247];
const WALL: Rgb = [70, 70, 70];
const CENTRE: Rgb = [200, 200, 200];
const EXIT: Rgb = [90, 170, 90];
const AGENT: Rgb = [20, 20, 20];
const PLACEHOLDER: Rgb = [230, 120, 40];
const LINKS: [Rgb; 4] = [[31, 119, 180], [214, 39, 40], [255, 127, 14], [148, 103, 189]];

/// An RGB image, row-major, `height × width × 3` bytes.
pub struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
    center: Vec2,
    scale: f64,
}

impl Canvas {
    /// A blank canvas of `width × height` pixels showing `span_m` metres across, centred on `center`.
    pub fn new(width: usize, height: usize, center: Vec2, span_m: f64) -> Self {
        let mut pixels = vec![0; width * height * 3];
        for px in pixels.chunks_mut(3) {
            px.copy_from_slice(&BACKGROUND);
        }
        Self { width, height, pixels, center, scale: width as f64 / span_m }
    }

    /// The pixels, `height × width × 3`.
    pub fn into_pixels(self) -> Vec<u8> {
        self.pixels
    }

    fn to_px(&self, p: Vec2) -> (f64, f64) {
        let x = (p.x - self.center.x) * self.scale + self.width as f64 / 2.0;
        let y = self.height as f64 / 2.0 - (p.y - self.center.y) * self.scale;
        (x, y)
    }

    fn disc_px(&mut self, cx: f64, cy: f64, r: f64, colour: Rgb, ring: bool) {
        let (x0, x1) = ((cx - r).floor().max(0.0) as i64, (cx + r).ceil().min(self.width as f64 - 1.0) as i64);
        let (y0, y1) = ((cy - r).floor().max(0.0) as i64, (cy + r).ceil().min(self.height as f64 - 1.0) as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d = ((x as f64 - cx).powi(2) + (y as f64 - cy).powi(2)).sqrt();
                if d <= r && (!ring || d >= r - 1.5) {
                    let i = (y as usize * self.width + x as usize) * 3;
                    self.pixels[i..i + 3].copy_from_slice(&colour);
                }
            }
        }
    }

    /// A filled disc of radius `r_m` metres (at least 1.5 px).
    pub fn disc(&mut self, p: Vec2, r_m: f64, colour: Rgb) {
        let (x, y) = self.to_px(p);
        self.disc_px(x, y, (r_m * self.scale).max(1.5), colour, false);
    }

    /// A ring of radius `r_m` metres.
    pub fn ring(&mut self, p: Vec2, r_m: f64, colour: Rgb) {
        let (x, y) = self.to_px(p);
        self.disc_px(x, y, (r_m * self.scale).max(2.5), colour, true);
    }

    /// A line `width_px` wide (only its part on the canvas is drawn).
    pub fn line(&mut self, a: Vec2, b: Vec2, width_px: f64, colour: Rgb) {
        let (a, b) = (self.to_px(a), self.to_px(b));
        let pad = width_px;
        let Some(((ax, ay), (bx, by))) = clip(a, b, (-pad, self.width as f64 + pad), (-pad, self.height as f64 + pad))
        else {
            return;
        };
        let len = (bx - ax).hypot(by - ay);
        let n = (len / 0.7).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            self.disc_px(ax + t * (bx - ax), ay + t * (by - ay), width_px / 2.0, colour, false);
        }
    }

    /// A polyline.
    pub fn polyline(&mut self, pts: &[Vec2], width_px: f64, colour: Rgb) {
        for w in pts.windows(2) {
            self.line(w[0], w[1], width_px, colour);
        }
    }
}

/// The part of segment a→b inside the box `xs` × `ys` (Liang–Barsky), if any.
fn clip(a: (f64, f64), b: (f64, f64), xs: (f64, f64), ys: (f64, f64)) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [(-dx, a.0 - xs.0), (dx, xs.1 - a.0), (-dy, a.1 - ys.0), (dy, ys.1 - a.1)] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some(((a.0 + t0 * dx, a.1 + t0 * dy), (a.0 + t1 * dx, a.1 + t1 * dy)))
}

/// Draws the env's current state: a `width × height` RGB image, `span_m` metres across,
/// centred on the formation.
pub fn render(env: &GalleryEnv, width: usize, height: usize, span_m: f64) -> Vec<u8> {
    let p = env.positions();
    let centre = p.iter().sum::<Vec2>() / p.len() as f64;
    let mut c = Canvas::new(width, height, centre, span_m);
    let course = env.course();
    c.polyline(course.centerline(), 1.0, CENTRE);
    let (exit, h) = course.point_at(course.exit_s);
    let n = Vec2::new(-h.sin(), h.cos());
    c.line(exit - 0.8 * n, exit + 0.8 * n, 2.0, EXIT);
    for w in course.gallery.walls() {
        c.polyline(w.points(), 4.0, WALL);
    }
    let r = env.config().agents.radius_m;
    for q in env.placeholders() {
        c.ring(*q, r, PLACEHOLDER);
    }
    for (j, link) in env.linkage().links().iter().enumerate() {
        let pts: Vec<Vec2> = link.agents.iter().map(|&a| p[a]).collect();
        c.polyline(&pts, 2.0, LINKS[j % LINKS.len()]);
    }
    for q in p {
        c.disc(*q, r, AGENT);
    }
    c.into_pixels()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_are_clipped_to_the_canvas() {
        let (xs, ys) = ((0.0, 10.0), (0.0, 10.0));
        assert_eq!(clip((-5.0, 5.0), (15.0, 5.0), xs, ys), Some(((0.0, 5.0), (10.0, 5.0))));
        assert_eq!(clip((2.0, 2.0), (3.0, 4.0), xs, ys), Some(((2.0, 2.0), (3.0, 4.0))));
        assert_eq!(clip((-5.0, -1.0), (15.0, -1.0), xs, ys), None);
        // A line a million kilometres long costs what its visible part costs.
        let mut c = Canvas::new(64, 48, Vec2::zeros(), 4.0);
        c.line(Vec2::new(-1e9, 0.0), Vec2::new(1e9, 0.0), 2.0, WALL);
        let px = c.into_pixels();
        assert_eq!(&px[(24 * 64 + 10) * 3..][..3], &WALL);
    }
}
