//! The patch as a diagram (`anacomp diagram`): the board drawn in the
//! notation of McClean's Figs. 6–9 and of the analogue-computing texts —
//! each component once, as its kind's symbol
//! ([`Kind::symbol`](crate::machine::components::Kind::symbol)), with its
//! name above it, its setting below it (a pot's dial from the sheet in
//! force, an integrator's IC) and its input gains at its inputs; every
//! patch cord a wire from the output jack of its source to the input jack
//! it feeds, routed by the signal flow ([`layout`]: a layered layout, left
//! to right, feedback wires drawn back around); an integral-square meter
//! as a voltmeter on its integrator; and, on a part (one figure of a
//! board), its open jacks and the outputs the rest of the board reads as
//! trunk lines named by the jacks at their other end.
//!
//! The drawing is one [`Scene`], computed once: [`Scene::svg`] writes it
//! as SVG text, [`Scene::png`] renders it to PNG.

pub mod layout;
pub mod scene;
pub mod symbols;

use std::collections::BTreeMap;

use crate::machine::board::BoardFile;
use crate::machine::components::SymbolContext;

use layout::{Edge, Item, Placed};
pub use scene::Scene;
use scene::{Anchor, Group, INK, Prim, Rgb, text_width};
use symbols::{Body, Extra};

/// Size of a component's name.
const NAME_SIZE: f64 = 11.0;
/// Size of a setting.
const SETTING_SIZE: f64 = 10.0;
/// Height of the name's line above a symbol.
const NAME_LINE: f64 = 15.0;
/// Height of the setting's line below a symbol.
const SETTING_LINE: f64 = 14.0;
/// Room on each side of a box's widest text.
const SIDE: f64 = 4.0;
/// Height of the heading (title and subtitle).
const HEADING: f64 = 44.0;
/// The wires' colour (dark blue: told from the symbols' black).
const WIRE: Rgb = (25, 55, 120);
/// The settings' colour.
const SETTING: Rgb = (130, 30, 30);
/// The wires' stroke width.
const WIRE_WIDTH: f64 = 1.1;

/// Where a part's trunk lines go on the whole board: the source of each
/// jack the part leaves open, and the jacks outside the part that each of
/// its outputs feeds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trunks {
    /// `NAME.jack` → the component that feeds it on the whole board.
    pub into: BTreeMap<String, String>,
    /// Component → the jacks outside the part it feeds.
    pub out: BTreeMap<String, Vec<String>>,
}

/// The trunk lines of `part` as `whole` (a board including it) wires them.
pub fn trunks(part: &BoardFile, whole: &BoardFile) -> Trunks {
    let inside = |name: &str| part.components.iter().any(|c| c.name() == name);
    let mut t = Trunks::default();
    for (from, to) in &whole.wires {
        let reader = to.split_once('.').map_or(to.as_str(), |(c, _)| c);
        match (inside(from), inside(reader)) {
            (false, true) => {
                t.into.insert(to.clone(), from.clone());
            }
            (true, false) => t.out.entry(from.clone()).or_default().push(to.clone()),
            _ => {}
        }
    }
    t
}

/// What the heading says: the title and a line of provenance.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Heading {
    /// The board's title.
    pub title: String,
    /// Board file, sheet and settings given.
    pub subtitle: String,
}

/// One box of the drawing before it is placed.
struct Piece {
    /// What it stands for (group class and data).
    class: &'static str,
    data: Vec<(&'static str, String)>,
    body: Body,
    name: String,
    setting: String,
    /// A component's shape and marks, or an extra.
    what: What,
    /// Jack names of its inputs.
    jacks: Vec<String>,
}

enum What {
    Component(crate::machine::components::Shape, Vec<String>),
    Extra(Extra),
}

impl Piece {
    /// The box the layout places: the symbol with its name above and its
    /// setting below, as wide as the widest of them.
    fn item(&self) -> Item {
        let wide = text_width(&self.name, NAME_SIZE, true)
            .max(text_width(&self.setting, SETTING_SIZE, false))
            .max(self.body.w)
            + 2.0 * SIDE;
        let dx = (wide - self.body.w) / 2.0;
        let below = if self.setting.is_empty() {
            4.0
        } else {
            SETTING_LINE
        };
        Item {
            width: wide,
            height: NAME_LINE + self.body.h + below,
            inputs: self
                .body
                .inputs
                .iter()
                .map(|p| (dx + p.0, NAME_LINE + p.1))
                .collect(),
            output: self.body.output.map(|p| (dx + p.0, NAME_LINE + p.1)),
        }
    }
}

/// The board as a diagram, with the pot settings in force (name →
/// setting and origin, as [`crate::machine::compiler::pot_table`] gives
/// them) and, for a part, its trunk lines.
pub fn diagram(
    board: &BoardFile,
    pots: &BTreeMap<String, (f64, String)>,
    trunks: &Trunks,
    heading: &Heading,
) -> Scene {
    let (pieces, edges, wires) = pieces(board, pots, trunks);
    let items: Vec<Item> = pieces.iter().map(Piece::item).collect();
    let placed = layout::layout(&items, &edges);
    scene(&pieces, &items, &wires, &placed, heading)
}

/// What each edge of the layout is: a board wire (its `from` and `to` as
/// written), a trunk line or a meter's lead.
enum Wire {
    Board(String, String),
    Trunk(String),
    Lead(String),
}

/// The boxes and edges being gathered.
#[derive(Default)]
struct Pieces {
    pieces: Vec<Piece>,
    edges: Vec<Edge>,
    wires: Vec<Wire>,
}

impl Pieces {
    /// Adds a box fed by `from` (at its input 0), or feeding input `port`
    /// of `to`, through `wire`.
    fn attach(
        &mut self,
        piece: Piece,
        from: Option<usize>,
        to: Option<(usize, usize)>,
        wire: Wire,
    ) {
        let at = self.pieces.len();
        let edge = match (from, to) {
            (Some(f), _) => Edge {
                from: f,
                to: at,
                port: 0,
            },
            (_, Some((t, port))) => Edge {
                from: at,
                to: t,
                port,
            },
            _ => return,
        };
        self.pieces.push(piece);
        self.edges.push(edge);
        self.wires.push(wire);
    }
}

/// The boxes and edges of the board: its components (in board order),
/// its wires, its meters, and its trunk lines.
fn pieces(
    board: &BoardFile,
    pots: &BTreeMap<String, (f64, String)>,
    trunks: &Trunks,
) -> (Vec<Piece>, Vec<Edge>, Vec<Wire>) {
    let mut all = Pieces {
        pieces: components(board, pots),
        ..Pieces::default()
    };
    let mut index: BTreeMap<&str, usize> = BTreeMap::new();
    for (k, c) in board.components.iter().enumerate() {
        index.entry(c.name()).or_insert(k);
    }
    let mut fed: Vec<Vec<bool>> = all
        .pieces
        .iter()
        .map(|p| vec![false; p.jacks.len()])
        .collect();
    for (from, to) in &board.wires {
        let reader = to.split_once('.').and_then(|(comp, jack)| {
            let t = *index.get(comp)?;
            Some((t, all.pieces[t].jacks.iter().position(|j| j == jack)?))
        });
        let Some((&f, (t, port))) = index.get(from.as_str()).zip(reader) else {
            continue;
        };
        fed[t][port] = true;
        all.edges.push(Edge {
            from: f,
            to: t,
            port,
        });
        all.wires.push(Wire::Board(from.clone(), to.clone()));
    }
    for m in &board.meters {
        if let Some(&at) = index.get(m.integrator.as_str()) {
            let data = vec![
                ("name", m.name.clone()),
                ("integrator", m.integrator.clone()),
            ];
            let meter = extra(Extra::Meter, "meter", &m.name, "meter", data);
            all.attach(meter, Some(at), None, Wire::Lead(m.name.clone()));
        }
    }
    for (t, open) in fed.iter().enumerate() {
        trunk_lines(&mut all, t, open, trunks);
    }
    (all.pieces, all.edges, all.wires)
}

/// Each component's box: its kind's symbol, with the pot setting in force.
fn components(board: &BoardFile, pots: &BTreeMap<String, (f64, String)>) -> Vec<Piece> {
    let reference = board.machine.reference;
    board
        .components
        .iter()
        .map(|c| {
            let kind = c.kind();
            let symbol = kind.symbol(&SymbolContext {
                reference,
                setting: pots.get(c.name()).map(|p| p.0),
            });
            let jacks = kind.jacks();
            Piece {
                class: "component",
                data: vec![
                    ("name", c.name().to_string()),
                    ("kind", c.label().to_string()),
                    ("setting", symbol.setting.clone()),
                    ("marks", symbol.marks.join(",")),
                ],
                body: symbols::body(symbol.shape, jacks.len()),
                name: c.name().to_string(),
                setting: symbol.setting.clone(),
                what: What::Component(symbol.shape, symbol.marks),
                jacks,
            }
        })
        .collect()
}

/// Component `t`'s trunk lines: a terminal at each jack nothing on the
/// board feeds (`fed` false), named by its source on the whole board, and
/// one at its output if the rest of the board reads it.
fn trunk_lines(all: &mut Pieces, t: usize, fed: &[bool], trunks: &Trunks) {
    for (port, _) in fed.iter().enumerate().filter(|(_, f)| !**f) {
        let jack = format!("{}.{}", all.pieces[t].name, all.pieces[t].jacks[port]);
        let (name, setting) = match trunks.into.get(&jack) {
            Some(src) => (format!("from {src}"), "trunk".to_string()),
            None => ("open".to_string(), String::new()),
        };
        let terminal = extra(
            Extra::TrunkIn,
            "terminal",
            &name,
            &setting,
            vec![("jack", jack.clone())],
        );
        all.attach(terminal, None, Some((t, port)), Wire::Trunk(jack));
    }
    let source = all.pieces[t].name.clone();
    if let Some(to) = trunks.out.get(&source) {
        let listed = if to.len() > 3 {
            format!("{} +{}", to[..2].join(", "), to.len() - 2)
        } else {
            to.join(", ")
        };
        let data = vec![("from", source.clone()), ("to", to.join(","))];
        let terminal = extra(
            Extra::TrunkOut,
            "terminal",
            &format!("to {listed}"),
            "trunk",
            data,
        );
        all.attach(terminal, Some(t), None, Wire::Trunk(source));
    }
}

/// A box that is not a component: a meter or a trunk line's terminal.
fn extra(
    e: Extra,
    class: &'static str,
    name: &str,
    setting: &str,
    data: Vec<(&'static str, String)>,
) -> Piece {
    let body = symbols::extra_body(e);
    let jacks = body.inputs.iter().map(|_| "in".to_string()).collect();
    Piece {
        class,
        data,
        body,
        name: name.into(),
        setting: setting.into(),
        what: What::Extra(e),
        jacks,
    }
}

fn text(
    at: (f64, f64),
    text: &str,
    size: f64,
    bold: bool,
    color: Rgb,
    class: &'static str,
) -> Prim {
    Prim::Text {
        at,
        text: text.into(),
        size,
        anchor: Anchor::Middle,
        bold,
        color,
        class,
    }
}

/// The heading's group: the title and the provenance line.
fn heading_group(heading: &Heading) -> Group {
    let line = |y: f64, text: &str, size: f64, bold: bool, class: &'static str| Prim::Text {
        at: (16.0, y),
        text: text.into(),
        size,
        anchor: Anchor::Start,
        bold,
        color: INK,
        class,
    };
    Group {
        class: "heading",
        data: Vec::new(),
        prims: vec![
            line(16.0, &heading.title, 15.0, true, "title"),
            line(34.0, &heading.subtitle, 10.5, false, "subtitle"),
        ],
    }
}

/// A piece's group at `(x, y)`: its symbol, name, setting and jacks.
fn piece_group(piece: &Piece, item: &Item, (x, y): (f64, f64)) -> Group {
    let body_at = (x + (item.width - piece.body.w) / 2.0, y + NAME_LINE);
    let mut prims = match &piece.what {
        What::Component(shape, marks) => symbols::draw(*shape, body_at, &piece.body, marks),
        What::Extra(e) => symbols::draw_extra(*e, body_at, &piece.body),
    };
    let cx = x + item.width / 2.0;
    prims.push(text(
        (cx, y + NAME_LINE / 2.0 - 0.5),
        &piece.name,
        NAME_SIZE,
        true,
        INK,
        "name",
    ));
    if !piece.setting.is_empty() {
        let sy = body_at.1 + piece.body.h + SETTING_LINE / 2.0 + 0.5;
        prims.push(text(
            (cx, sy),
            &piece.setting,
            SETTING_SIZE,
            false,
            SETTING,
            "setting",
        ));
    }
    if piece.class == "component" {
        for (j, p) in piece.jacks.iter().zip(&item.inputs) {
            prims.push(Prim::Jack {
                at: (x + p.0, y + p.1),
                name: j.clone(),
            });
        }
        if let Some(p) = item.output {
            prims.push(Prim::Jack {
                at: (x + p.0, y + p.1),
                name: "out".into(),
            });
        }
    }
    Group {
        class: piece.class,
        data: piece.data.clone(),
        prims,
    }
}

/// The placed pieces and routes as a scene, under the heading.
fn scene(
    pieces: &[Piece],
    items: &[Item],
    wires: &[Wire],
    placed: &Placed,
    heading: &Heading,
) -> Scene {
    let shift = |p: (f64, f64)| (p.0, p.1 + HEADING);
    let mut groups = vec![heading_group(heading)];
    for ((w, route), fb) in wires.iter().zip(&placed.routes).zip(&placed.feedback) {
        let (class, data) = match w {
            Wire::Board(from, to) => (
                "wire",
                vec![
                    ("from", from.clone()),
                    ("to", to.clone()),
                    ("feedback", fb.to_string()),
                ],
            ),
            Wire::Trunk(jack) => ("trunk", vec![("jack", jack.clone())]),
            Wire::Lead(meter) => ("lead", vec![("meter", meter.clone())]),
        };
        groups.push(Group {
            class,
            data,
            prims: vec![Prim::Line {
                points: route.iter().map(|&p| shift(p)).collect(),
                width: WIRE_WIDTH,
                color: WIRE,
            }],
        });
    }
    for ((piece, item), &corner) in pieces.iter().zip(items).zip(&placed.boxes) {
        groups.push(piece_group(piece, item, shift(corner)));
    }
    groups.push(Group {
        class: "junctions",
        data: Vec::new(),
        prims: placed
            .junctions
            .iter()
            .map(|&p| Prim::Circle {
                center: shift(p),
                radius: 2.3,
                filled: true,
                color: WIRE,
            })
            .collect(),
    });
    let title_width = 32.0
        + text_width(&heading.title, 15.0, true).max(text_width(&heading.subtitle, 10.5, false));
    Scene {
        width: placed.size.0.max(title_width),
        height: placed.size.1 + HEADING,
        groups,
    }
}
