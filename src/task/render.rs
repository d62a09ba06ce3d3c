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

    /// A line `width_px` wide.
    pub fn line(&mut self, a: Vec2, b: Vec2, width_px: f64, colour: Rgb) {
        let ((ax, ay), (bx, by)) = (self.to_px(a), self.to_px(b));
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
