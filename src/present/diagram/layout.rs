//! A layered (Sugiyama-style) layout with ports, written for patch
//! diagrams: boxes with input ports on their left and one output port on
//! their right, wires routed orthogonally between the columns.
//!
//! 1. **Feedback.** A depth-first search from the sources (boxes nothing
//!    feeds), then from the rest in the caller's order, marks the wires
//!    that close a loop (to a box on the search's stack): the feedback
//!    wires, drawn back around.
//! 2. **Columns.** Each box goes in the column after the latest box it
//!    reads (longest path, a feedback wire counted reversed); a source, and
//!    a box in a plain chain (a pot), then moves right to just before its
//!    first reader, so a pot sits at the input it sets.
//! 3. **Slots.** A wire that skips columns runs through a slot (a dummy)
//!    in each column between; a feedback wire leaves its source rightwards,
//!    turns, and runs leftwards through a slot in every column from its
//!    source's to its reader's, then turns into the reader's input from the
//!    left. The slots of wires from one output running the same way are
//!    shared, so a fanned-out signal is one line that branches.
//! 4. **Order.** Barycentre sweeps over the columns, keeping the order
//!    with the fewest crossings between adjacent columns.
//! 5. **Heights.** Each column's boxes and slots, in their order and at
//!    least a gap apart, placed as near as possible (least squares, solved
//!    exactly by pooling adjacent violators) to where their ports line up
//!    with the ports they connect to, sweeping left and right.
//! 6. **Channels.** Between two columns each net (one output's wires
//!    there) is a vertical track and the horizontals to its pins; tracks
//!    are assigned so no two verticals overlap and no horizontal runs along
//!    another (a net with a pin on the right at the height of another
//!    net's pin on the left takes a track to that net's right). Nets that
//!    turn back on one side get the tracks nearest that side.
//!
//! Nothing here knows what a box stands for.

use std::collections::{BTreeMap, HashMap};

/// One box to place: its size and its ports, relative to its top left.
#[derive(Debug, Clone, PartialEq)]
pub struct Item {
    /// Width, including its labels.
    pub width: f64,
    /// Height, including its labels.
    pub height: f64,
    /// Each input port.
    pub inputs: Vec<(f64, f64)>,
    /// The output port, if it has one.
    pub output: Option<(f64, f64)>,
}

/// A wire from `from`'s output to input `port` of `to`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Edge {
    /// The box whose output drives it.
    pub from: usize,
    /// The box it feeds.
    pub to: usize,
    /// The input port of `to`.
    pub port: usize,
}

/// The layout: where each box is, each wire's route, and the junctions.
#[derive(Debug, Clone, Default)]
pub struct Placed {
    /// Each box's top left.
    pub boxes: Vec<(f64, f64)>,
    /// Each wire's route, from its source's output port to its reader's
    /// input port, corner by corner.
    pub routes: Vec<Vec<(f64, f64)>>,
    /// Whether each wire is a feedback wire (drawn back around).
    pub feedback: Vec<bool>,
    /// Points where three or more wire segments meet (drawn as dots).
    pub junctions: Vec<(f64, f64)>,
    /// The extent of everything placed.
    pub size: (f64, f64),
}

/// Least vertical gap between two boxes in a column.
const GAP: f64 = 10.0;
/// Least vertical gap between a wire slot and anything else.
const SLOT_GAP: f64 = 8.0;
/// Distance between the tracks of a channel.
const TRACK: f64 = 9.0;
/// Least width of a channel.
const MIN_CHANNEL: f64 = 28.0;
/// Margin around the whole layout.
const MARGIN: f64 = 16.0;
/// Two heights closer than this are taken as one.
const EPS: f64 = 0.5;

/// Something in a column: a box, or a slot a wire runs through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Node {
    Box(usize),
    Slot(usize),
}

/// A wire slot: the output it carries, which way, and its column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
struct SlotKey {
    source: usize,
    back: bool,
    layer: usize,
}

/// Lays out `items` joined by `edges`; `items` in the caller's order
/// (which breaks ties).
pub fn layout(items: &[Item], edges: &[Edge]) -> Placed {
    if items.is_empty() {
        return Placed {
            size: (2.0 * MARGIN, 2.0 * MARGIN),
            ..Placed::default()
        };
    }
    let feedback = feedback_edges(items.len(), edges);
    let layer = layers(items.len(), edges, &feedback);
    let mut graph = Graph::build(items, edges, &feedback, &layer);
    graph.order();
    graph.heights();
    graph.route()
}

/// The wires that close a loop, found by a depth-first search from the
/// sources, then from every box not yet reached, in order.
fn feedback_edges(n: usize, edges: &[Edge]) -> Vec<bool> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut fed = vec![false; n];
    for (k, e) in edges.iter().enumerate() {
        out[e.from].push(k);
        fed[e.to] = true;
    }
    let mut back = vec![false; edges.len()];
    let mut state = vec![0u8; n]; // 0 new, 1 on the stack, 2 done
    let roots = (0..n)
        .filter(|&v| !fed[v])
        .chain((0..n).filter(|&v| fed[v]));
    for root in roots {
        if state[root] != 0 {
            continue;
        }
        let mut stack = vec![(root, 0usize)];
        state[root] = 1;
        while let Some(&mut (v, ref mut next)) = stack.last_mut() {
            if let Some(&k) = out[v].get(*next) {
                *next += 1;
                let w = edges[k].to;
                match state[w] {
                    0 => {
                        state[w] = 1;
                        stack.push((w, 0));
                    }
                    1 => back[k] = true,
                    _ => {}
                }
            } else {
                state[v] = 2;
                stack.pop();
            }
        }
    }
    back
}

/// Each box's column: longest path over the wires (feedback wires
/// reversed), then sources and plain chains moved right to just before
/// their first reader.
fn layers(n: usize, edges: &[Edge], back: &[bool]) -> Vec<usize> {
    let arcs: Vec<(usize, usize)> = edges
        .iter()
        .zip(back)
        .filter(|(e, _)| e.from != e.to)
        .map(|(e, &b)| if b { (e.to, e.from) } else { (e.from, e.to) })
        .collect();
    let mut succ: Vec<Vec<usize>> = vec![Vec::new(); n];
    let mut indeg = vec![0usize; n];
    let mut pred_count = vec![0usize; n];
    for &(a, b) in &arcs {
        if !succ[a].contains(&b) {
            succ[a].push(b);
            indeg[b] += 1;
            pred_count[b] += 1;
        }
    }
    // Kahn's order, ties by index.
    let mut topo = Vec::with_capacity(n);
    let mut ready: std::collections::BTreeSet<usize> = (0..n).filter(|&v| indeg[v] == 0).collect();
    while let Some(&v) = ready.iter().next() {
        ready.remove(&v);
        topo.push(v);
        for &w in &succ[v] {
            indeg[w] -= 1;
            if indeg[w] == 0 {
                ready.insert(w);
            }
        }
    }
    let mut layer = vec![0usize; n];
    for &v in &topo {
        for &w in &succ[v] {
            layer[w] = layer[w].max(layer[v] + 1);
        }
    }
    for &v in topo.iter().rev() {
        let movable = pred_count[v] == 0 || (pred_count[v] == 1 && succ[v].len() == 1);
        if let Some(first) = succ[v].iter().map(|&w| layer[w]).min().filter(|_| movable) {
            layer[v] = layer[v].max(first.saturating_sub(1));
        }
    }
    layer
}

/// One end of a segment in a channel: which side, and the node there.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pin {
    /// On the channel's right side (the next column's left).
    right: bool,
    node: Node,
    /// The input port, for a box's input.
    port: Option<usize>,
}

/// A segment of a wire inside one channel, between two pins.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    channel: usize,
    from: Pin,
    to: Pin,
}

/// A segment as crossings are counted: its net's key, its kind (0 across,
/// 1 turning back on the left, 2 on the right) and its ends' positions.
type Crossing = ((Node, bool), u8, f64, f64);

/// Each node's place in its column, boxes and slots apart (rebuilt at
/// every look at the order, so by vectors, not a hash map).
struct Index {
    boxes: Vec<usize>,
    slots: Vec<usize>,
}

impl Index {
    /// The place of `node` in its column.
    fn of(&self, node: Node) -> usize {
        match node {
            Node::Box(b) => self.boxes[b],
            Node::Slot(s) => self.slots[s],
        }
    }
}

/// The layered graph being laid out.
struct Graph<'a> {
    items: &'a [Item],
    /// The columns, each top to bottom.
    columns: Vec<Vec<Node>>,
    /// Each slot's column.
    slot_layer: Vec<usize>,
    /// Each box's column (fixed: ordering moves nodes within columns).
    box_layer: Vec<usize>,
    /// Each wire's segments, in order from source to reader.
    paths: Vec<Vec<Segment>>,
    feedback: Vec<bool>,
    /// Each node's top (slots: their height).
    y: HashMap<Node, f64>,
    /// Each column's width.
    widths: Vec<f64>,
}

impl<'a> Graph<'a> {
    fn build(items: &'a [Item], edges: &[Edge], back: &[bool], layer: &[usize]) -> Self {
        let depth = layer.iter().max().map_or(1, |m| m + 1);
        let mut slots = Slots {
            columns: vec![Vec::new(); depth],
            ..Slots::default()
        };
        for (i, &l) in layer.iter().enumerate() {
            slots.columns[l].push(Node::Box(i));
        }
        let paths = edges
            .iter()
            .zip(back)
            .map(|(e, &is_back)| {
                let (lf, lt) = (layer[e.from], layer[e.to]);
                if !is_back && lt > lf {
                    slots.forward(e, lf, lt)
                } else {
                    slots.back(e, lf, lt)
                }
            })
            .collect();
        Self {
            items,
            columns: slots.columns,
            slot_layer: slots.layers,
            box_layer: layer.to_vec(),
            paths,
            feedback: back.to_vec(),
            y: HashMap::new(),
            widths: Vec::new(),
        }
    }

    fn is_box_in(&self, node: Node) -> Option<&Item> {
        match node {
            Node::Box(i) => Some(&self.items[i]),
            Node::Slot(_) => None,
        }
    }

    fn height(&self, node: Node) -> f64 {
        self.is_box_in(node).map_or(0.0, |it| it.height)
    }

    fn gap(&self, a: Node, b: Node) -> f64 {
        match (a, b) {
            (Node::Box(_), Node::Box(_)) => GAP,
            _ => SLOT_GAP,
        }
    }

    /// A pin's height offset from its node's top.
    fn offset(&self, pin: &Pin) -> f64 {
        match (self.is_box_in(pin.node), pin.port) {
            (Some(it), Some(p)) => it.inputs.get(p).map_or(it.height / 2.0, |q| q.1),
            (Some(it), None) => it.output.map_or(it.height / 2.0, |q| q.1),
            (None, _) => 0.0,
        }
    }

    /// Every segment once (shared slots give equal segments).
    fn segments(&self) -> Vec<Segment> {
        let mut all: Vec<Segment> = Vec::new();
        for s in self.paths.iter().flatten() {
            if !all.contains(s) {
                all.push(*s);
            }
        }
        all
    }

    /// Barycentre sweeps, keeping the order with the fewest crossings.
    fn order(&mut self) {
        let segments = self.segments();
        let mut best = (self.crossings(&segments), self.columns.clone());
        for round in 0..24 {
            let down = round % 2 == 0;
            let layers: Vec<usize> = if down {
                (0..self.columns.len()).collect()
            } else {
                (0..self.columns.len()).rev().collect()
            };
            for l in layers {
                self.sort_column(l, down, &segments);
            }
            let c = self.crossings(&segments);
            if c < best.0 {
                best = (c, self.columns.clone());
            }
        }
        self.columns = best.1;
        self.transpose(&segments);
    }

    /// The position of a pin's node in its column, with its port's share.
    fn position(&self, index: &Index, pin: &Pin) -> f64 {
        let at = index.of(pin.node) as f64;
        match (self.is_box_in(pin.node), pin.port) {
            (Some(it), Some(_)) if it.height > 0.0 => {
                at + 0.8 * (self.offset(pin) / it.height - 0.5)
            }
            _ => at,
        }
    }

    /// Each node's place in its column.
    fn index(&self) -> Index {
        let mut index = Index {
            boxes: vec![0; self.box_layer.len()],
            slots: vec![0; self.slot_layer.len()],
        };
        for col in &self.columns {
            for (k, &n) in col.iter().enumerate() {
                match n {
                    Node::Box(b) => index.boxes[b] = k,
                    Node::Slot(s) => index.slots[s] = k,
                }
            }
        }
        index
    }

    /// The column (layer) a node is in.
    fn layer_of(&self, node: Node) -> usize {
        match node {
            Node::Slot(s) => self.slot_layer[s],
            Node::Box(b) => self.box_layer[b],
        }
    }

    /// Sorts column `l` by the barycentre of its neighbours in the column
    /// before it (`down`) or after it.
    fn sort_column(&mut self, l: usize, down: bool, segments: &[Segment]) {
        let index = self.index();
        let mut sums: HashMap<Node, (f64, f64)> = HashMap::new();
        for s in segments {
            let (fl, tl) = (self.layer_of(s.from.node), self.layer_of(s.to.node));
            for (me, other, ml, ol) in [(&s.from, &s.to, fl, tl), (&s.to, &s.from, tl, fl)] {
                if ml != l {
                    continue;
                }
                let wanted = if down { ol + 1 == l } else { ol == l + 1 };
                let same = ol == l;
                if wanted || same {
                    let w = if same { 0.5 } else { 1.0 };
                    let e = sums.entry(me.node).or_insert((0.0, 0.0));
                    e.0 += w * self.position(&index, other);
                    e.1 += w;
                }
            }
        }
        let col = &mut self.columns[l];
        let mut keyed: Vec<(f64, usize, Node)> = col
            .iter()
            .enumerate()
            .map(|(k, &n)| {
                let b = sums
                    .get(&n)
                    .filter(|s| s.1 > 0.0)
                    .map_or(k as f64, |s| s.0 / s.1);
                (b, k, n)
            })
            .collect();
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        *col = keyed.into_iter().map(|(_, _, n)| n).collect();
    }

    /// Crossings between the segments of each channel (all channels, or
    /// only those in `only`), counted by the order of their ends: two
    /// crossing segments whose ends are in opposite orders; a segment
    /// turning back on one side and one with an end on that side between
    /// its ends; two turning back on one side, interleaved.
    fn crossings(&self, segments: &[Segment]) -> usize {
        self.crossings_in(segments, None)
    }

    fn crossings_in(&self, segments: &[Segment], only: Option<(usize, usize)>) -> usize {
        let index = self.index();
        // (channel) → (source key, kind: 0 across / 1 left turn / 2 right turn, a, b)
        let mut by_channel: BTreeMap<usize, Vec<Crossing>> = BTreeMap::new();
        for s in segments {
            if only.is_some_and(|(a, b)| s.channel != a && s.channel != b) {
                continue;
            }
            let key = (s.from.node, s.from.right);
            let (pa, pb) = (self.position(&index, &s.from), self.position(&index, &s.to));
            let entry = match (s.from.right, s.to.right) {
                (false, true) => (key, 0, pa, pb),
                (true, false) => (key, 0, pb, pa),
                (false, false) => (key, 1, pa.min(pb), pa.max(pb)),
                (true, true) => (key, 2, pa.min(pb), pa.max(pb)),
            };
            by_channel.entry(s.channel).or_default().push(entry);
        }
        let between = |v: f64, lo: f64, hi: f64| v > lo && v < hi;
        let mut count = 0;
        for segs in by_channel.values() {
            for (i, a) in segs.iter().enumerate() {
                for b in &segs[i + 1..] {
                    if a.0 == b.0 {
                        continue;
                    }
                    let crosses = match (a.1, b.1) {
                        (0, 0) => (a.2 - b.2) * (a.3 - b.3) < 0.0,
                        (1, 0) => between(b.2, a.2, a.3),
                        (0, 1) => between(a.2, b.2, b.3),
                        (2, 0) => between(b.3, a.2, a.3),
                        (0, 2) => between(a.3, b.2, b.3),
                        (x, y) if x == y => between(b.2, a.2, a.3) != between(b.3, a.2, a.3),
                        _ => false,
                    };
                    count += usize::from(crosses);
                }
            }
        }
        count
    }

    /// Swaps neighbours in each column while that removes crossings.
    fn transpose(&mut self, segments: &[Segment]) {
        for _ in 0..8 {
            let mut better = false;
            for l in 0..self.columns.len() {
                for k in 1..self.columns[l].len() {
                    let before = self.crossings_in(segments, Some((l, l + 1)));
                    self.columns[l].swap(k - 1, k);
                    if self.crossings_in(segments, Some((l, l + 1))) < before {
                        better = true;
                    } else {
                        self.columns[l].swap(k - 1, k);
                    }
                }
            }
            if !better {
                break;
            }
        }
    }

    /// Every connection of a node to a node in a neighbouring column: its
    /// own port offset, the other node, the other's port offset.
    fn connections(&self) -> HashMap<Node, Vec<(f64, Node, f64)>> {
        let mut out: HashMap<Node, Vec<(f64, Node, f64)>> = HashMap::new();
        for s in self.segments() {
            let (fl, tl) = (self.layer_of(s.from.node), self.layer_of(s.to.node));
            if fl == tl {
                continue;
            }
            let (fo, to) = (self.offset(&s.from), self.offset(&s.to));
            out.entry(s.from.node)
                .or_default()
                .push((fo, s.to.node, to));
            out.entry(s.to.node)
                .or_default()
                .push((to, s.from.node, fo));
        }
        out
    }

    /// Places each column's nodes: stacked first, then pulled towards the
    /// heights that line their ports up with their neighbours'.
    fn heights(&mut self) {
        for col in &self.columns {
            let mut top = 0.0;
            let mut prev: Option<Node> = None;
            for &n in col {
                if let Some(p) = prev {
                    top += self.gap(p, n);
                }
                self.y.insert(n, top);
                top += self.height(n);
                prev = Some(n);
            }
        }
        let links = self.connections();
        let count = self.columns.len();
        for round in 0..40 {
            let layers: Vec<usize> = if round % 2 == 0 {
                (0..count).collect()
            } else {
                (0..count).rev().collect()
            };
            for l in layers {
                self.relax_column(l, &links);
            }
        }
        // Everything down so the highest top is at 0.
        let least = self.y.values().copied().fold(f64::INFINITY, f64::min);
        for v in self.y.values_mut() {
            *v -= least;
        }
    }

    /// Column `l` as near as it can be to where its links want it.
    fn relax_column(&mut self, l: usize, links: &HashMap<Node, Vec<(f64, Node, f64)>>) {
        let col = self.columns[l].clone();
        if col.is_empty() {
            return;
        }
        let mut wanted = Vec::with_capacity(col.len());
        let mut weights = Vec::with_capacity(col.len());
        for &n in &col {
            let here = self.y[&n];
            match links.get(&n).filter(|v| !v.is_empty()) {
                Some(v) => {
                    let sum: f64 = v
                        .iter()
                        .map(|(mine, other, theirs)| self.y[other] + theirs - mine)
                        .sum();
                    wanted.push(sum / v.len() as f64);
                    weights
                        .push(v.len() as f64 + if matches!(n, Node::Slot(_)) { 1.0 } else { 0.0 });
                }
                None => {
                    wanted.push(here);
                    weights.push(0.05);
                }
            }
        }
        // z_k = y_k − (the least room the nodes above take): z must not fall.
        let mut shift = Vec::with_capacity(col.len());
        let mut acc = 0.0;
        for (k, &n) in col.iter().enumerate() {
            if k > 0 {
                acc += self.height(col[k - 1]) + self.gap(col[k - 1], n);
            }
            shift.push(acc);
        }
        let targets: Vec<f64> = wanted.iter().zip(&shift).map(|(w, s)| w - s).collect();
        let z = isotonic(&targets, &weights);
        for (k, &n) in col.iter().enumerate() {
            self.y.insert(n, z[k] + shift[k]);
        }
    }

    /// Each channel's nets: the segments of one output there, with their
    /// pins.
    fn nets(&self) -> Vec<Vec<Net>> {
        let mut nets: Vec<Vec<Net>> = vec![Vec::new(); self.columns.len() + 1];
        for s in &self.segments() {
            let (from, to) = (self.pin_y(&s.from), self.pin_y(&s.to));
            let list = &mut nets[s.channel];
            let key = (s.from.node, s.from.right);
            let k = list.iter().position(|n| n.key == key).unwrap_or_else(|| {
                list.push(Net {
                    key,
                    pins: vec![(s.from.right, from)],
                    track: None,
                });
                list.len() - 1
            });
            let net = &mut list[k];
            if !net
                .pins
                .iter()
                .any(|p| p.0 == s.to.right && (p.1 - to).abs() < EPS)
            {
                net.pins.push((s.to.right, to));
            }
        }
        nets
    }

    /// Routes every wire: column positions, channel tracks, corners.
    fn route(mut self) -> Placed {
        self.widths = self
            .columns
            .iter()
            .map(|c| {
                c.iter()
                    .filter_map(|&n| self.is_box_in(n).map(|it| it.width))
                    .fold(12.0, f64::max)
            })
            .collect();
        let mut nets = self.nets();
        let tracks: Vec<usize> = nets.iter_mut().map(|n| assign_tracks(n)).collect();
        let geometry = Geometry::new(&self.widths, &tracks);
        let boxes: Vec<(f64, f64)> = (0..self.items.len())
            .map(|i| {
                let n = Node::Box(i);
                let l = self.layer_of(n);
                let it = &self.items[i];
                (
                    geometry.col_x[l] + (self.widths[l] - it.width) / 2.0,
                    MARGIN + self.y[&n],
                )
            })
            .collect();
        let routes: Vec<Vec<(f64, f64)>> = self
            .paths
            .iter()
            .map(|path| simplify(self.corners(path, &nets, &geometry, &boxes)))
            .collect();
        let junctions = junctions(&routes);
        let height = 2.0 * MARGIN
            + (0..self.items.len())
                .map(|i| self.y[&Node::Box(i)] + self.items[i].height)
                .chain(self.y.values().copied())
                .fold(0.0, f64::max);
        Placed {
            boxes,
            routes,
            feedback: self.feedback,
            junctions,
            size: (geometry.width, height),
        }
    }

    /// A wire's corners: from its source's output port through each
    /// channel's track to its reader's input port.
    fn corners(
        &self,
        path: &[Segment],
        nets: &[Vec<Net>],
        g: &Geometry,
        boxes: &[(f64, f64)],
    ) -> Vec<(f64, f64)> {
        let mut pts: Vec<(f64, f64)> = Vec::new();
        if let Node::Box(i) = path[0].from.node {
            let out = self.items[i].output.unwrap_or((self.items[i].width, 0.0));
            pts.push((boxes[i].0 + out.0, boxes[i].1 + out.1));
        }
        // The height the route runs through its last slot at: a slot
        // reached straight across is passed at the height the route came
        // in at, so a route never jogs by less than EPS but at a jack.
        let mut through: Option<f64> = None;
        for s in path {
            let track = nets[s.channel]
                .iter()
                .find(|n| n.key == (s.from.node, s.from.right))
                .and_then(|n| n.track);
            let ya = match (s.from.node, through) {
                (Node::Slot(_), Some(y)) => y,
                _ => MARGIN + self.pin_y(&s.from),
            };
            let mut yb = MARGIN + self.pin_y(&s.to);
            if track.is_none() && matches!(s.to.node, Node::Slot(_)) {
                yb = ya;
            }
            let (xa, xb) = (g.pin_x(&s.from, s.channel), g.pin_x(&s.to, s.channel));
            pts.push((xa, ya));
            match track {
                Some(t) => {
                    let xt = g.track_x(s.channel, t);
                    pts.push((xt, ya));
                    pts.push((xt, yb));
                }
                // Straight across (the two ends line up within EPS).
                None => pts.push((xb, ya)),
            }
            pts.push((xb, yb));
            through = Some(yb);
        }
        let last = path[path.len() - 1];
        if let (Node::Box(i), Some(p)) = (last.to.node, last.to.port) {
            let port = self.items[i].inputs.get(p).copied().unwrap_or((0.0, 0.0));
            pts.push((boxes[i].0 + port.0, boxes[i].1 + port.1));
        }
        pts
    }

    /// A pin's height (without the margin).
    fn pin_y(&self, pin: &Pin) -> f64 {
        self.y[&pin.node] + self.offset(pin)
    }
}

/// Where the columns and channels lie across the drawing.
struct Geometry {
    /// Each column's left edge.
    col_x: Vec<f64>,
    /// Each column's width.
    widths: Vec<f64>,
    /// Each channel's width and number of tracks.
    channels: Vec<(f64, usize)>,
    /// The whole width.
    width: f64,
}

impl Geometry {
    fn new(widths: &[f64], tracks: &[usize]) -> Self {
        let channels: Vec<(f64, usize)> = tracks
            .iter()
            .map(|&t| (MIN_CHANNEL.max((t as f64 + 1.0) * TRACK), t))
            .collect();
        let mut col_x = Vec::with_capacity(widths.len());
        let mut x = MARGIN;
        for (c, w) in widths.iter().enumerate() {
            x += channels[c].0;
            col_x.push(x);
            x += w;
        }
        let width = x + channels[channels.len() - 1].0 + MARGIN;
        Self {
            col_x,
            widths: widths.to_vec(),
            channels,
            width,
        }
    }

    /// Channel `c`'s left edge.
    fn left(&self, c: usize) -> f64 {
        if c == 0 {
            MARGIN
        } else {
            self.col_x[c - 1] + self.widths[c - 1]
        }
    }

    /// Track `t` of channel `c`, the tracks spread evenly over it.
    fn track_x(&self, c: usize, t: usize) -> f64 {
        let (w, n) = self.channels[c];
        self.left(c) + (t as f64 + 1.0) * w / (n as f64 + 1.0)
    }

    /// Where a pin of channel `c` is across.
    fn pin_x(&self, pin: &Pin, c: usize) -> f64 {
        if pin.right {
            self.col_x.get(c).copied().unwrap_or(self.width - MARGIN)
        } else {
            self.left(c)
        }
    }
}

/// The columns being filled with wire slots.
#[derive(Default)]
struct Slots {
    columns: Vec<Vec<Node>>,
    /// Each slot by its key.
    ids: BTreeMap<SlotKey, usize>,
    /// Each slot's column.
    layers: Vec<usize>,
}

impl Slots {
    /// The slot of `key`, made (at the bottom of its column) if new.
    fn get(&mut self, key: SlotKey) -> Node {
        let id = match self.ids.get(&key) {
            Some(&id) => id,
            None => {
                let id = self.layers.len();
                self.layers.push(key.layer);
                self.columns[key.layer].push(Node::Slot(id));
                self.ids.insert(key, id);
                id
            }
        };
        Node::Slot(id)
    }

    /// A wire from column `lf` forward to column `lt`: through a slot in
    /// each column between.
    fn forward(&mut self, e: &Edge, lf: usize, lt: usize) -> Vec<Segment> {
        let mut segs = Vec::new();
        let mut prev = Node::Box(e.from);
        for l in lf + 1..lt {
            let s = self.get(SlotKey {
                source: e.from,
                back: false,
                layer: l,
            });
            segs.push(seg(l, prev, s));
            prev = s;
        }
        segs.push(Segment {
            channel: lt,
            from: left_pin(prev),
            to: reader(e),
        });
        segs
    }

    /// A feedback wire: out to the right, leftwards through a slot in each
    /// column from the source's to the reader's, into the reader from the
    /// left.
    fn back(&mut self, e: &Edge, lf: usize, lt: usize) -> Vec<Segment> {
        let mut segs = Vec::new();
        let mut prev: Option<Node> = None;
        for l in (lt..=lf.max(lt)).rev() {
            let s = self.get(SlotKey {
                source: e.from,
                back: true,
                layer: l,
            });
            let into = Pin {
                right: false,
                node: s,
                port: None,
            };
            segs.push(match prev {
                None => Segment {
                    channel: lf + 1,
                    from: left_pin(Node::Box(e.from)),
                    to: into,
                },
                Some(p) => Segment {
                    channel: l + 1,
                    from: right_pin(p),
                    to: into,
                },
            });
            prev = Some(s);
        }
        segs.push(Segment {
            channel: lt,
            from: right_pin(prev.unwrap_or(Node::Box(e.from))),
            to: reader(e),
        });
        segs
    }
}

/// The reader's input pin of a wire.
fn reader(e: &Edge) -> Pin {
    Pin {
        right: true,
        node: Node::Box(e.to),
        port: Some(e.port),
    }
}

/// A slot's left end: on the right of the channel before its column.
fn right_pin(node: Node) -> Pin {
    Pin {
        right: true,
        node,
        port: None,
    }
}

/// A segment from `a`'s right (it is to the channel's left) to `b`'s left.
fn seg(channel: usize, a: Node, b: Node) -> Segment {
    Segment {
        channel,
        from: left_pin(a),
        to: Pin {
            right: true,
            node: b,
            port: None,
        },
    }
}

/// The pin of an output or a slot's right end: on the channel's left.
fn left_pin(node: Node) -> Pin {
    Pin {
        right: false,
        node,
        port: None,
    }
}

/// One output's wires in one channel: its pins (side, height) and track.
#[derive(Debug, Clone)]
struct Net {
    key: (Node, bool),
    pins: Vec<(bool, f64)>,
    track: Option<usize>,
}

impl Net {
    fn span(&self) -> (f64, f64) {
        let lo = self.pins.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = self
            .pins
            .iter()
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max);
        (lo, hi)
    }
    fn sides(&self) -> (bool, bool) {
        (
            self.pins.iter().any(|p| !p.0),
            self.pins.iter().any(|p| p.0),
        )
    }
}

/// Gives each net that needs one a track (0 nearest the channel's left);
/// returns the number of tracks.
fn assign_tracks(nets: &mut [Net]) -> usize {
    // Groups, left to right: nets turning back on the left, nets crossing,
    // nets turning back on the right.
    let group = |n: &Net| match n.sides() {
        (true, false) => 0,
        (false, true) => 2,
        _ => 1,
    };
    let mut used = 0;
    for g in 0..3 {
        let members: Vec<usize> = (0..nets.len())
            .filter(|&k| group(&nets[k]) == g)
            .filter(|&k| {
                let (lo, hi) = nets[k].span();
                hi - lo > EPS || g != 1
            })
            .collect();
        let before = must_be_left(nets, &members);
        // Kahn's order over the constraints, by span's top; a cycle is
        // broken at the earliest remaining net.
        let mut left: Vec<usize> = members.clone();
        left.sort_by(|&a, &b| nets[a].span().0.total_cmp(&nets[b].span().0));
        let mut placed: Vec<(usize, usize)> = Vec::new(); // (net, track)
        let mut done: Vec<usize> = Vec::new();
        while !left.is_empty() {
            let pick = left
                .iter()
                .position(|a| {
                    before.get(a).is_none_or(|bs| {
                        bs.iter().all(|b| done.contains(b) || !members.contains(b))
                    })
                })
                .unwrap_or(0);
            let a = left.remove(pick);
            let least = before
                .get(&a)
                .map(|bs| {
                    bs.iter()
                        .filter_map(|b| placed.iter().find(|p| p.0 == *b).map(|p| p.1 + 1))
                        .max()
                        .unwrap_or(0)
                })
                .unwrap_or(0);
            let (lo, hi) = nets[a].span();
            let mut t = least;
            while placed.iter().any(|&(o, ot)| {
                ot == t && {
                    let (olo, ohi) = nets[o].span();
                    olo <= hi + SLOT_GAP / 2.0 && lo <= ohi + SLOT_GAP / 2.0
                }
            }) {
                t += 1;
            }
            placed.push((a, t));
            done.push(a);
        }
        let width = placed.iter().map(|p| p.1 + 1).max().unwrap_or(0);
        for (a, t) in placed {
            nets[a].track = Some(used + t);
        }
        used += width;
    }
    used
}

/// For each net, the nets whose track must be left of its own: those
/// with a pin on the channel's left at the height of one of its pins on
/// the right (else their horizontals would run along each other).
fn must_be_left(nets: &[Net], members: &[usize]) -> HashMap<usize, Vec<usize>> {
    let mut before: HashMap<usize, Vec<usize>> = HashMap::new();
    for &a in members {
        for &b in members {
            let clash = a != b
                && nets[a].pins.iter().any(|pa| {
                    pa.0 && nets[b]
                        .pins
                        .iter()
                        .any(|pb| !pb.0 && (pa.1 - pb.1).abs() < EPS)
                });
            if clash {
                before.entry(a).or_default().push(b);
            }
        }
    }
    before
}

/// The route without repeated points and without corners that are not
/// corners (three points on one line).
fn simplify(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for p in points {
        if out
            .last()
            .is_some_and(|q| (q.0 - p.0).abs() < 1e-9 && (q.1 - p.1).abs() < 1e-9)
        {
            continue;
        }
        if out.len() >= 2 {
            let (a, b) = (out[out.len() - 2], out[out.len() - 1]);
            let colinear = ((a.0 - b.0).abs() < 1e-9 && (b.0 - p.0).abs() < 1e-9)
                || ((a.1 - b.1).abs() < 1e-9 && (b.1 - p.1).abs() < 1e-9);
            let turns_back =
                colinear && ((b.0 - a.0) * (p.0 - b.0) < 0.0 || (b.1 - a.1) * (p.1 - b.1) < 0.0);
            if colinear && !turns_back {
                out.pop();
            }
        }
        out.push(p);
    }
    out
}

/// Points where three or more segment ends of the routes meet, each
/// counted once per distinct direction.
fn junctions(routes: &[Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    // Every unit direction leaving every point on a route (corners and
    // points where a segment of another route passes).
    let key = |p: (f64, f64)| ((p.0 * 100.0).round() as i64, (p.1 * 100.0).round() as i64);
    let mut arms: HashMap<(i64, i64), Vec<(i8, i8)>> = HashMap::new();
    let dir = |a: (f64, f64), b: (f64, f64)| -> (i8, i8) {
        (
            (b.0 - a.0).signum() as i8 * i8::from((b.0 - a.0).abs() > 1e-9),
            (b.1 - a.1).signum() as i8 * i8::from((b.1 - a.1).abs() > 1e-9),
        )
    };
    let mut points: Vec<(f64, f64)> = routes.iter().flatten().copied().collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    points.dedup_by(|a, b| key(*a) == key(*b));
    for r in routes {
        for w in r.windows(2) {
            let (a, b) = (w[0], w[1]);
            // A jog of less than a unit (two ends lined up within EPS) is
            // no arm: it would put a dot on a straight line.
            if (a.0 - b.0).abs() + (a.1 - b.1).abs() < 1.0 {
                continue;
            }
            for &p in &points {
                let on = on_segment(p, a, b);
                if !on {
                    continue;
                }
                let e = arms.entry(key(p)).or_default();
                let at_a = key(p) == key(a);
                let at_b = key(p) == key(b);
                if !at_a {
                    let d = dir(p, a);
                    if !e.contains(&d) {
                        e.push(d);
                    }
                }
                if !at_b {
                    let d = dir(p, b);
                    if !e.contains(&d) {
                        e.push(d);
                    }
                }
            }
        }
    }
    points
        .into_iter()
        .filter(|p| arms.get(&key(*p)).is_some_and(|a| a.len() >= 3))
        .collect()
}

/// Whether `p` lies on the axis-parallel segment `a`–`b`.
fn on_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> bool {
    let within = |v: f64, x: f64, y: f64| v >= x.min(y) - 0.005 && v <= x.max(y) + 0.005;
    within(p.0, a.0, b.0) && within(p.1, a.1, b.1)
}

/// Least squares `Σ w (z − t)²` with `z` not falling: pool adjacent
/// violators.
fn isotonic(targets: &[f64], weights: &[f64]) -> Vec<f64> {
    // Blocks: (mean, weight, count).
    let mut blocks: Vec<(f64, f64, usize)> = Vec::with_capacity(targets.len());
    for (&t, &w) in targets.iter().zip(weights) {
        blocks.push((t, w, 1));
        while blocks.len() >= 2 && blocks[blocks.len() - 2].0 > blocks[blocks.len() - 1].0 {
            let b = blocks.pop().expect("two blocks");
            let a = blocks.pop().expect("two blocks");
            let w = a.1 + b.1;
            blocks.push(((a.0 * a.1 + b.0 * b.1) / w, w, a.2 + b.2));
        }
    }
    blocks
        .into_iter()
        .flat_map(|(m, _, c)| std::iter::repeat_n(m, c))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn item() -> Item {
        Item {
            width: 40.0,
            height: 30.0,
            inputs: vec![(0.0, 10.0), (0.0, 20.0)],
            output: Some((40.0, 15.0)),
        }
    }

    #[test]
    fn pooling_keeps_order_and_least_squares() {
        assert_eq!(
            isotonic(&[1.0, 3.0, 2.0], &[1.0, 1.0, 1.0]),
            vec![1.0, 2.5, 2.5]
        );
        assert_eq!(isotonic(&[3.0, 1.0], &[1.0, 3.0]), vec![1.5, 1.5]);
    }

    #[test]
    fn a_loop_has_one_feedback_wire_and_routes_end_on_their_ports() {
        let items = vec![item(), item(), item()];
        let edges = vec![
            Edge {
                from: 0,
                to: 1,
                port: 0,
            },
            Edge {
                from: 1,
                to: 2,
                port: 0,
            },
            Edge {
                from: 2,
                to: 1,
                port: 1,
            },
        ];
        let p = layout(&items, &edges);
        assert_eq!(p.feedback, vec![false, false, true]);
        for (e, r) in edges.iter().zip(&p.routes) {
            let out = items[e.from].output.unwrap();
            let inp = items[e.to].inputs[e.port];
            let (a, b) = (p.boxes[e.from], p.boxes[e.to]);
            assert_eq!(r[0], (a.0 + out.0, a.1 + out.1));
            assert_eq!(*r.last().unwrap(), (b.0 + inp.0, b.1 + inp.1));
            for w in r.windows(2) {
                assert!(w[0].0 == w[1].0 || w[0].1 == w[1].1, "orthogonal: {r:?}");
            }
        }
        // The feedback wire leaves to the right and comes back from the left.
        let fb = &p.routes[2];
        assert!(
            fb[1].0 > fb[0].0 && fb[fb.len() - 2].0 < fb[fb.len() - 1].0,
            "{fb:?}"
        );
    }
}
