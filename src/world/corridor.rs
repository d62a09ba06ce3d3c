//! The random galleries' corridors: keyframes of the corridor's offset from the centre line
//! and its half-width, and the side walls they make along a centre line.

use crate::sim::geometry::Vec2;
use crate::world::centreline::{Piece, centre};

/// Sampling of arcs and smooth ramps (m).
const STEP: f64 = 0.1;

/// At arc length `s`, the corridor's centre is `offset` from the centre line (+ left) and
/// `half` wide on either side of it (m).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Key {
    pub s: f64,
    pub offset: f64,
    pub half: f64,
}

/// The corridor (offset, half-width) at `s`: keyframes joined linearly (sharp) or by a cosine.
fn corridor(keys: &[Key], s: f64, sharp: bool) -> (f64, f64) {
    let Some(i) = keys.iter().rposition(|k| k.s <= s) else { return (keys[0].offset, keys[0].half) };
    let Some(b) = keys.get(i + 1) else { return (keys[i].offset, keys[i].half) };
    let a = keys[i];
    let mut t = if b.s > a.s { (s - a.s) / (b.s - a.s) } else { 1.0 };
    if !sharp {
        t = 0.5 - 0.5 * (std::f64::consts::PI * t).cos();
    }
    (a.offset + t * (b.offset - a.offset), a.half + t * (b.half - a.half))
}

/// Drops vertices in line with their neighbours.
fn simplify(points: Vec<Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(points.len());
    for p in points {
        if let [.., a, b] = out[..] {
            let (u, v) = (b - a, p - b);
            if (u.x * v.y - u.y * v.x).abs() < 1e-9 && u.dot(&v) > 0.0 {
                *out.last_mut().expect("two points") = p;
                continue;
            }
        }
        if out.last().is_none_or(|q| (q - p).norm() > 1e-6) {
            out.push(p);
        }
    }
    out
}

/// The centre line, left wall and right wall of the corridor of `keys` along `pieces` over
/// `length` m, sampled at every key (the last one only with `exact_end`: else the last ramp
/// runs on to the end, as the generator always drew it), every piece's end and every `STEP`
/// along arcs and smooth ramps.
pub(crate) fn side_walls(
    pieces: &[Piece],
    keys: &[Key],
    sharp: bool,
    length: f64,
    exact_end: bool,
) -> (Vec<Vec2>, Vec<Vec2>, Vec<Vec2>) {
    let mut stations: Vec<f64> = vec![0.0, length];
    let mut s0 = 0.0;
    for q in pieces {
        let n = if q.turn == 0.0 { 1 } else { (q.length / STEP).ceil() as usize };
        stations.extend((1..=n).map(|i| s0 + q.length * i as f64 / n as f64));
        s0 += q.length;
    }
    for w in keys.windows(2) {
        stations.push(w[0].s);
        if !sharp {
            let n = ((w[1].s - w[0].s) / STEP).ceil() as usize;
            stations.extend((1..n).map(|i| w[0].s + (w[1].s - w[0].s) * i as f64 / n as f64));
        }
    }
    if exact_end {
        stations.extend(keys.last().map(|k| k.s));
    }
    stations.retain(|s| (0.0..=length).contains(s));
    stations.sort_by(f64::total_cmp);
    stations.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let (mut centre_line, mut up, mut lo) = (Vec::new(), Vec::new(), Vec::new());
    for &s in &stations {
        let (p, h) = centre(pieces, s);
        let normal = Vec2::new(-h.sin(), h.cos());
        let (offset, half) = corridor(keys, s, sharp);
        centre_line.push(p);
        up.push(p + normal * (offset + half));
        lo.push(p + normal * (offset - half));
    }
    (simplify(centre_line), simplify(up), simplify(lo))
}
