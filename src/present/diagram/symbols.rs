//! The symbols of the patch diagram, drawn from a
//! [`Shape`](crate::machine::components::Shape): each one's size, its
//! ports (inputs on the left, output on the right) and its strokes, in the
//! notation of the analogue-computing texts: amplifiers as triangles with
//! the gain written at each input, the integrator with its input block and
//! feedback capacitor, the pot as a circle with its wiper, the computing
//! units as boxes marked with what they compute, sources as terminals.

use crate::machine::components::Shape;

use super::scene::{Anchor, INK, Prim};

/// Distance between two inputs of one symbol.
pub const PITCH: f64 = 14.0;
/// Stroke width of the symbols.
const STROKE: f64 = 1.3;
/// Size of the input marks (gains).
pub const MARK_SIZE: f64 = 9.0;
/// Height of an integrator's capacitor, above its triangle.
const CAPACITOR: f64 = 12.0;
/// Width of an integrator's input block.
const BLOCK: f64 = 14.0;

/// A symbol's extent and ports, relative to its top left.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
    /// Each input port.
    pub inputs: Vec<(f64, f64)>,
    /// The output port (none for a meter or a trunk line out).
    pub output: Option<(f64, f64)>,
}

/// What else the diagram draws besides the components.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Extra {
    /// An integral-square meter read on an integrator.
    Meter,
    /// A trunk line coming in from the rest of the board (an open jack).
    TrunkIn,
    /// A trunk line going out to the rest of the board.
    TrunkOut,
}

/// Heights of `n` inputs spread over a side `top`…`top + h`.
fn spread(n: usize, top: f64, h: f64) -> Vec<(f64, f64)> {
    let pad = (h - n as f64 * PITCH) / 2.0;
    (0..n)
        .map(|k| (0.0, top + pad + PITCH * (k as f64 + 0.5)))
        .collect()
}

/// The height of a side taking `n` inputs.
fn side(n: usize, least: f64) -> f64 {
    (n as f64 * PITCH + 8.0).max(least)
}

/// A triangle's width for its height.
fn triangle_width(h: f64) -> f64 {
    (0.8 * h).clamp(30.0, 52.0)
}

/// The body of a component's symbol with `n` input jacks.
pub fn body(shape: Shape, n: usize) -> Body {
    let boxed = |w: f64, least: f64| {
        let h = side(n, least);
        Body {
            w,
            h,
            inputs: spread(n, 0.0, h),
            output: Some((w, h / 2.0)),
        }
    };
    match shape {
        Shape::Summer | Shape::OpenAmplifier | Shape::Limiter => {
            let h = side(n, 36.0);
            let w = triangle_width(h);
            Body {
                w,
                h,
                inputs: spread(n, 0.0, h),
                output: Some((w, h / 2.0)),
            }
        }
        Shape::Inverter => {
            let h = side(n, 28.0);
            Body {
                w: 26.0,
                h,
                inputs: spread(n, 0.0, h),
                output: Some((26.0, h / 2.0)),
            }
        }
        Shape::Integrator => {
            let t = side(n, 36.0);
            let w = BLOCK + triangle_width(t) + 6.0;
            Body {
                w,
                h: CAPACITOR + t,
                inputs: spread(n, CAPACITOR, t),
                output: Some((w, CAPACITOR + t / 2.0)),
            }
        }
        Shape::Pot => boxed(24.0, 24.0),
        Shape::Squarer | Shape::FunctionGenerator => boxed(36.0, 28.0),
        Shape::Multiplier => boxed(34.0, 36.0),
        Shape::Switch { .. } => boxed(46.0, 50.0),
        Shape::Reference { .. } => boxed(20.0, 20.0),
        Shape::Ground => Body {
            w: 22.0,
            h: 20.0,
            inputs: Vec::new(),
            output: Some((22.0, 4.0)),
        },
        Shape::TimeBase | Shape::Noise => boxed(36.0, 28.0),
    }
}

/// The body of an extra.
pub fn extra_body(extra: Extra) -> Body {
    match extra {
        Extra::Meter => Body {
            w: 24.0,
            h: 24.0,
            inputs: vec![(0.0, 12.0)],
            output: None,
        },
        Extra::TrunkIn => Body {
            w: 12.0,
            h: 10.0,
            inputs: Vec::new(),
            output: Some((12.0, 5.0)),
        },
        Extra::TrunkOut => Body {
            w: 12.0,
            h: 10.0,
            inputs: vec![(0.0, 5.0)],
            output: None,
        },
    }
}

fn line(points: Vec<(f64, f64)>) -> Prim {
    Prim::Line {
        points,
        width: STROKE,
        color: INK,
    }
}

fn polygon(points: Vec<(f64, f64)>) -> Prim {
    Prim::Polygon {
        points,
        width: STROKE,
    }
}

fn circle(center: (f64, f64), radius: f64) -> Prim {
    Prim::Circle {
        center,
        radius,
        filled: false,
        color: INK,
    }
}

fn label(at: (f64, f64), text: &str, size: f64, anchor: Anchor, class: &'static str) -> Prim {
    Prim::Text {
        at,
        text: text.into(),
        size,
        anchor,
        bold: false,
        color: INK,
        class,
    }
}

fn rect(x: f64, y: f64, w: f64, h: f64) -> Prim {
    polygon(vec![(x, y), (x + w, y), (x + w, y + h), (x, y + h)])
}

/// The strokes of a component's symbol at `o` (its top left), with the
/// mark of each input jack.
pub fn draw(shape: Shape, o: (f64, f64), b: &Body, marks: &[String]) -> Vec<Prim> {
    let mut out = match shape {
        Shape::Summer | Shape::Inverter | Shape::OpenAmplifier | Shape::Limiter => {
            amplifier(shape, o, b)
        }
        Shape::Integrator => integrator(o, b),
        Shape::Switch { relay } => switch(relay, o, b),
        _ => unit(shape, o, b),
    };
    // Marks just inside the input side: left-aligned on a triangle or a
    // switch, centred in an integrator's input block.
    let (dx, anchor) = match shape {
        Shape::Integrator => (BLOCK / 2.0, Anchor::Middle),
        _ => (3.0, Anchor::Start),
    };
    for (m, p) in marks.iter().zip(&b.inputs) {
        if !m.is_empty() {
            out.push(label((o.0 + dx, o.1 + p.1), m, MARK_SIZE, anchor, "mark"));
        }
    }
    out
}

/// A triangle (summer, inverter, open amplifier, limiter).
fn amplifier(shape: Shape, (x, y): (f64, f64), b: &Body) -> Vec<Prim> {
    let mut out = vec![polygon(vec![
        (x, y),
        (x + b.w, y + b.h / 2.0),
        (x, y + b.h),
    ])];
    let c = (x + 0.5 * b.w, y + b.h / 2.0);
    if shape == Shape::OpenAmplifier {
        out.push(label((c.0 + 1.0, c.1), "∞", 11.0, Anchor::Middle, "glyph"));
    }
    if shape == Shape::Limiter {
        out.push(line(vec![
            (c.0 - 3.0, c.1 + 4.0),
            (c.0 + 1.0, c.1 + 4.0),
            (c.0 + 5.0, c.1 - 4.0),
            (c.0 + 9.0, c.1 - 4.0),
        ]));
    }
    out
}

/// The integrator: input block, triangle, and the feedback capacitor
/// from the block over to the output.
fn integrator((x, y): (f64, f64), b: &Body) -> Vec<Prim> {
    let t = b.h - CAPACITOR;
    let top = y + CAPACITOR;
    let tip = (x + b.w - 6.0, top + t / 2.0);
    let out_port = b.output.unwrap_or((b.w, 0.0));
    let cx = x + BLOCK + (b.w - BLOCK - 6.0) / 2.0;
    let lead = y + 5.0;
    vec![
        rect(x, top, BLOCK, t),
        polygon(vec![(x + BLOCK, top), tip, (x + BLOCK, top + t)]),
        line(vec![tip, (x + out_port.0, y + out_port.1)]),
        line(vec![
            (x + BLOCK / 2.0, top),
            (x + BLOCK / 2.0, lead),
            (cx - 2.5, lead),
        ]),
        line(vec![(cx - 2.5, y), (cx - 2.5, y + 10.0)]),
        line(vec![(cx + 2.5, y), (cx + 2.5, y + 10.0)]),
        line(vec![
            (cx + 2.5, lead),
            (x + b.w - 2.0, lead),
            (x + b.w - 2.0, tip.1),
        ]),
    ]
}

/// The comparator's switch: two contacts, the arm, and the control's
/// coil (relay) or comparator.
fn switch(relay: bool, (x, y): (f64, f64), b: &Body) -> Vec<Prim> {
    let mut out = vec![rect(x, y, b.w, b.h)];
    let contacts: Vec<(f64, f64)> = b
        .inputs
        .iter()
        .take(2)
        .map(|p| (x + 24.0, y + p.1))
        .collect();
    for &c in &contacts {
        out.push(Prim::Circle {
            center: c,
            radius: 1.8,
            filled: true,
            color: INK,
        });
    }
    let pivot = (x + b.w - 6.0, y + b.h / 2.0);
    if let Some(&c1) = contacts.first() {
        out.push(line(vec![pivot, (c1.0 + 1.0, c1.1 + 2.5)]));
    }
    let o = b.output.unwrap_or((b.w, 0.0));
    out.push(line(vec![pivot, (x + o.0, y + o.1)]));
    if let Some(&(_, cy)) = b.inputs.get(2) {
        let cy = y + cy;
        out.push(if relay {
            rect(x + 20.0, cy - 4.0, 12.0, 8.0)
        } else {
            polygon(vec![
                (x + 20.0, cy - 5.0),
                (x + 30.0, cy),
                (x + 20.0, cy + 5.0),
            ])
        });
    }
    out
}

/// A pot, a box unit (squarer, multiplier, function generator, time
/// base, noise) or a source (reference, ground).
fn unit(shape: Shape, (x, y): (f64, f64), b: &Body) -> Vec<Prim> {
    let at = |p: (f64, f64)| (x + p.0, y + p.1);
    let c = at((b.w / 2.0, b.h / 2.0));
    match shape {
        Shape::Pot => {
            let (p, q) = ((c.0 - 6.0, c.1 + 6.0), (c.0 + 6.0, c.1 - 6.0));
            vec![
                circle(c, b.w / 2.0),
                line(vec![p, q]),
                line(vec![(q.0 - 4.5, q.1), q, (q.0, q.1 + 4.5)]),
            ]
        }
        Shape::Squarer | Shape::Multiplier | Shape::FunctionGenerator => {
            let (text, size) = match shape {
                Shape::Squarer => ("x²", 12.0),
                Shape::Multiplier => ("×", 16.0),
                _ => ("f(x)", 11.0),
            };
            vec![
                rect(x, y, b.w, b.h),
                label(c, text, size, Anchor::Middle, "glyph"),
            ]
        }
        Shape::Reference { positive } => {
            let sign = if positive { "+" } else { "−" };
            vec![
                circle(c, b.w / 2.0 - 1.0),
                label(c, sign, 13.0, Anchor::Middle, "glyph"),
            ]
        }
        Shape::Ground => {
            let o = b.output.unwrap_or((b.w, 4.0));
            let cx = x + 9.0;
            let mut out = vec![line(vec![at(o), (cx, y + o.1), (cx, y + 9.0)])];
            for (k, half) in [8.0, 5.0, 2.0].iter().enumerate() {
                let yy = y + 9.0 + 4.0 * k as f64;
                out.push(line(vec![(cx - half, yy), (cx + half, yy)]));
            }
            out
        }
        Shape::TimeBase => vec![
            rect(x, y, b.w, b.h),
            line(vec![
                at((7.0, b.h - 7.0)),
                at((13.0, b.h - 7.0)),
                at((b.w - 7.0, 7.0)),
            ]),
        ],
        _ => {
            // The noise generator's random wave.
            let zig = [0.0, -5.0, 3.0, -2.0, 6.0, -6.0, 2.0, 4.0, -3.0, 0.0];
            let step = (b.w - 12.0) / (zig.len() - 1) as f64;
            let wave = zig
                .iter()
                .enumerate()
                .map(|(k, d)| at((6.0 + step * k as f64, b.h / 2.0 + d)))
                .collect();
            vec![rect(x, y, b.w, b.h), line(wave)]
        }
    }
}

/// The strokes of an extra at `o`.
pub fn draw_extra(extra: Extra, o: (f64, f64), b: &Body) -> Vec<Prim> {
    let (x, y) = o;
    match extra {
        Extra::Meter => {
            let c = (x + b.w / 2.0, y + b.h / 2.0);
            vec![
                circle(c, b.w / 2.0),
                line(vec![
                    (c.0 - 7.0, c.1 + 1.0),
                    (c.0 - 4.0, c.1 - 4.0),
                    (c.0, c.1 - 5.5),
                    (c.0 + 4.0, c.1 - 4.0),
                    (c.0 + 7.0, c.1 + 1.0),
                ]),
                line(vec![(c.0, c.1 + 6.0), (c.0 + 4.0, c.1 - 3.0)]),
                Prim::Circle {
                    center: (c.0, c.1 + 6.0),
                    radius: 1.5,
                    filled: true,
                    color: INK,
                },
            ]
        }
        Extra::TrunkIn => vec![
            line(vec![(x + 8.0, y + 5.0), (x + b.w, y + 5.0)]),
            circle((x + 4.0, y + 5.0), 4.0),
        ],
        Extra::TrunkOut => vec![
            line(vec![(x, y + 5.0), (x + 4.0, y + 5.0)]),
            circle((x + 8.0, y + 5.0), 4.0),
        ],
    }
}
