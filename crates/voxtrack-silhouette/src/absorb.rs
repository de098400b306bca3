//! Absorption of newly static objects by component (thesis §2.2.2: "a new object in the
//! scene must be absorbed into the background over time"), without absorbing a person who
//! keeps still.
//!
//! After each frame the foreground mask is summarised on a grid of [`CELL_PX`]×[`CELL_PX`]
//! cells (foreground pixels, *fresh* pixels — foreground with a new colour this frame,
//! `candidate_frames ≤ 1` — and *ready* pixels, which have kept one colour for at least
//! `absorb_static_frames`). Cells holding at least [`CELL_MIN_FG_PX`] foreground pixels
//! are joined into 8-connected components (the coarse grid bridges gaps of a few pixels, so
//! a limb stays joined to its body). A component
//! - **moves** this frame when its fresh pixels are at least [`MOTION_MIN_PX`] and
//!   [`MOTION_MIN_FRACTION`] of its pixels; its motion *streak* counts consecutive moving
//!   frames, carried over from the components of the previous frame it overlaps;
//! - is **protected** (taken for the person) when its streak reaches
//!   [`MOTION_STREAK_FRAMES`] — an object that pops in or is put down is fresh for one
//!   frame only, a person keeps producing fresh pixels — or when it is the *heir* of a
//!   component protected in the previous frame. Each previous component has one heir: of
//!   the current components overlapping it, a moving one before a still one, then the
//!   largest. So a person who stops moving stays protected for as long as they stay,
//!   while an object the person walked past (or left behind) loses the protection when
//!   the two split; streaks pass to heirs only.
//! - the largest component is shielded for this frame only unless a protected component
//!   holds at least [`SHIELD_MIN_FRACTION`] of its pixels: a person who keeps still from
//!   the first frame on (the seated person of the Utrecht recording, never seen moving)
//!   is not absorbed because of a few small moving specks elsewhere.
//!
//! - a protected component can hold a static object the person stands beside (the 8×8
//!   cells bridge gaps of up to about 15 pixels, so a box the person walks past stays in
//!   the person's component for as long as they are near it). Such a component is split at
//!   the pixel scale (8-connected): a piece that is still this frame (not moving by the
//!   test above), whose pixels are at least [`STATIC_PIECE_READY_FRACTION`] ready (it has
//!   kept its colours for `absorb_static_frames`), and which is smaller than a moving
//!   piece of the same component, is a static object beside the person: its ready pixels
//!   are absorbed. The person is the moving piece; a person who keeps still has no moving
//!   piece, so nothing of them is split off, and a still body part of a moving person is
//!   absorbed only if it is cut off from the moving part at the pixel scale and has not
//!   changed for `absorb_static_frames`.
//!
//! Ready pixels of unprotected, unshielded components (and of sparse cells with no
//! protected neighbour) are absorbed: their candidate colour becomes the heaviest mode (as
//! [`PixelMixture`](crate::mixture::PixelMixture)'s own absorption) and their mask bit is
//! cleared. Both mixture implementations call the same code here, so they stay bit-exact.

use crate::cleanup::{Run, find, push_runs, union};
use crate::mixture::MixtureStep;
use voxtrack_core::Mask;

/// Side of a summary cell, pixels (one byte of a mask word).
pub const CELL_PX: usize = 8;
/// A cell with fewer foreground pixels joins no component.
pub const CELL_MIN_FG_PX: u32 = 3;
/// Fewest fresh pixels for a component to count as moving.
pub const MOTION_MIN_PX: u32 = 20;
/// Smallest fraction of fresh pixels for a component to count as moving.
pub const MOTION_MIN_FRACTION: f32 = 0.02;
/// Consecutive moving frames after which a component is taken for the person.
pub const MOTION_STREAK_FRAMES: u32 = 3;
/// The largest component is shielded unless a protected component holds at least this
/// fraction of its pixels (small moving specks do not stand for the person).
pub const SHIELD_MIN_FRACTION: f32 = 0.25;

/// A still piece of a protected component is taken for a static object when at least
/// this fraction of its pixels are ready.
pub const STATIC_PIECE_READY_FRACTION: f32 = 0.9;

const NONE: u32 = u32::MAX;

/// One 8-connected piece of the pixel mask inside a protected component.
#[derive(Debug, Clone, Copy, Default)]
struct Piece {
    fg: u32,
    fresh: u32,
    ready: u32,
    /// The cell component it lies in (`NONE`: none, `NONE - 1`: several).
    comp: u32,
}

/// Whether a set of `fg` pixels, `fresh` of them fresh, moves this frame.
fn is_moving(fg: u32, fresh: u32) -> bool {
    let needed = (MOTION_MIN_FRACTION * fg as f32).max(MOTION_MIN_PX as f32);
    fresh as f32 >= needed
}

/// Access to the candidate state of a model's pixels.
pub(crate) trait CandidateAccess {
    /// Consecutive foreground frames pixel (x, y) kept its candidate colour.
    fn candidate_frames(&self, x: usize, y: usize) -> u32;
    /// Absorbs pixel (x, y)'s candidate into the background.
    fn absorb(&mut self, x: usize, y: usize, s: &MixtureStep);
}

#[derive(Debug, Clone, Copy, Default)]
struct Component {
    fg: u32,
    fresh: u32,
    ready: u32,
    /// Largest streak of the previous components it overlaps.
    prev_streak: u32,
    streak: u32,
    moving: bool,
    inherits: bool,
    /// Protected (passed on to the next frame).
    protected: bool,
    /// Protected for this frame only.
    shielded: bool,
}

/// The per-camera state of component absorption (cell grid, previous components).
#[derive(Debug, Clone, Default)]
pub(crate) struct StaticAbsorber {
    cells_w: usize,
    cells_h: usize,
    fg: Vec<u32>,
    fresh: Vec<u32>,
    ready: Vec<u32>,
    label: Vec<u32>,
    prev_label: Vec<u32>,
    parent: Vec<u32>,
    comps: Vec<Component>,
    prev_comps: Vec<Component>,
    heir: Vec<u32>,
    absorbed_px: usize,
    runs: Vec<Run>,
    row_first: Vec<usize>,
    run_parent: Vec<u32>,
    pieces: Vec<Piece>,
    piece_of_root: Vec<u32>,
    /// Per cell component: fg of its largest moving piece.
    moving_piece_fg: Vec<u32>,
}

impl StaticAbsorber {
    /// Forgets the previous components.
    pub(crate) fn reset(&mut self) {
        self.prev_label.clear();
        self.prev_comps.clear();
        self.cells_w = 0;
        self.cells_h = 0;
    }

    /// Pixels absorbed in the last frame.
    pub(crate) fn absorbed_px(&self) -> usize {
        self.absorbed_px
    }

    /// Summarises `mask`, updates the components and absorbs the ready pixels of static
    /// components that are not the person.
    pub(crate) fn process(&mut self, mask: &mut Mask, state: &mut impl CandidateAccess, s: &MixtureStep) {
        self.absorbed_px = 0;
        let threshold = s.absorb_static_frames;
        let (width, height) = (mask.width(), mask.height());
        let (cw, ch) = (width.div_ceil(CELL_PX), height.div_ceil(CELL_PX));
        if (cw, ch) != (self.cells_w, self.cells_h) {
            self.cells_w = cw;
            self.cells_h = ch;
            self.prev_label.clear();
            self.prev_label.resize(cw * ch, NONE);
            self.prev_comps.clear();
        }
        let cells = cw * ch;
        for v in [&mut self.fg, &mut self.fresh, &mut self.ready] {
            v.clear();
            v.resize(cells, 0);
        }
        let mut any = false;
        for y in 0..height {
            let row = (y / CELL_PX) * cw;
            for (j, &word) in mask.row(y).iter().enumerate() {
                let mut bits = word;
                while bits != 0 {
                    let l = bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    let x = 64 * j + l;
                    let c = row + x / CELL_PX;
                    let n = state.candidate_frames(x, y);
                    self.fg[c] += 1;
                    self.fresh[c] += u32::from(n <= 1);
                    self.ready[c] += u32::from(threshold > 0 && n >= threshold);
                    any = true;
                }
            }
        }
        self.label.clear();
        self.label.resize(cells, NONE);
        self.comps.clear();
        if any {
            self.label_components();
            self.link_to_previous();
            if threshold > 0 {
                if self.comps.iter().any(|c| c.protected && c.ready > 0) {
                    self.split_static_pieces(mask, state, s);
                }
                self.absorb(mask, state, s);
            }
        }
        std::mem::swap(&mut self.label, &mut self.prev_label);
        std::mem::swap(&mut self.comps, &mut self.prev_comps);
    }

    fn label_components(&mut self) {
        let (cw, ch) = (self.cells_w, self.cells_h);
        self.parent.clear();
        self.parent.extend(0..(cw * ch) as u32);
        let occupied = |fg: &[u32], cx: usize, cy: usize| fg[cy * cw + cx] >= CELL_MIN_FG_PX;
        for cy in 0..ch {
            for cx in 0..cw {
                if !occupied(&self.fg, cx, cy) {
                    continue;
                }
                let c = (cy * cw + cx) as u32;
                if cx > 0 && occupied(&self.fg, cx - 1, cy) {
                    union(&mut self.parent, c, c - 1);
                }
                if cy > 0 {
                    for nx in cx.saturating_sub(1)..(cx + 2).min(cw) {
                        if occupied(&self.fg, nx, cy - 1) {
                            union(&mut self.parent, c, ((cy - 1) * cw + nx) as u32);
                        }
                    }
                }
            }
        }
        for c in 0..cw * ch {
            if self.fg[c] < CELL_MIN_FG_PX {
                continue;
            }
            let root = find(&mut self.parent, c as u32) as usize;
            if self.label[root] == NONE {
                self.label[root] = self.comps.len() as u32;
                self.comps.push(Component::default());
            }
            let id = self.label[root];
            self.label[c] = id;
            let comp = &mut self.comps[id as usize];
            comp.fg += self.fg[c];
            comp.fresh += self.fresh[c];
            comp.ready += self.ready[c];
        }
        for comp in &mut self.comps {
            comp.moving = is_moving(comp.fg, comp.fresh);
        }
    }

    fn link_to_previous(&mut self) {
        // The heir of each previous component: of the current components overlapping it,
        // a moving one before a still one, then the largest (then the first).
        self.heir.clear();
        self.heir.resize(self.prev_comps.len(), NONE);
        for (c, &id) in self.label.iter().enumerate() {
            let p = self.prev_label[c];
            if id == NONE || p == NONE {
                continue;
            }
            let heir = &mut self.heir[p as usize];
            let key = |i: u32| {
                let comp = &self.comps[i as usize];
                (comp.moving, comp.fg, std::cmp::Reverse(i))
            };
            if *heir == NONE || key(id) > key(*heir) {
                *heir = id;
            }
        }
        for (c, &id) in self.label.iter().enumerate() {
            let p = self.prev_label[c];
            if id == NONE || p == NONE || self.heir[p as usize] != id {
                continue;
            }
            let (comp, prev) = (&mut self.comps[id as usize], &self.prev_comps[p as usize]);
            comp.prev_streak = comp.prev_streak.max(prev.streak);
            comp.inherits |= prev.protected;
        }
        for comp in &mut self.comps {
            comp.streak = if comp.moving { comp.prev_streak.saturating_add(1) } else { 0 };
            comp.protected = comp.inherits || comp.streak >= MOTION_STREAK_FRAMES;
        }
        let mut largest: Option<usize> = None;
        for (i, comp) in self.comps.iter().enumerate() {
            if largest.is_none_or(|b| comp.fg > self.comps[b].fg) {
                largest = Some(i);
            }
        }
        if let Some(l) = largest {
            let needed = SHIELD_MIN_FRACTION * self.comps[l].fg as f32;
            let person_seen = self.comps.iter().any(|c| c.protected && c.fg as f32 >= needed);
            if !person_seen {
                self.comps[l].shielded = true;
            }
        }
    }

    /// The cell component of the occupied cell holding pixel (x, y), if it is protected.
    fn protected_comp_at(&self, x: usize, y: usize) -> Option<u32> {
        let id = self.label[(y / CELL_PX) * self.cells_w + x / CELL_PX];
        (id != NONE && self.comps[id as usize].protected).then_some(id)
    }

    /// Splits protected components into 8-connected pixel pieces and absorbs the ready
    /// pixels of still, nearly all-ready pieces smaller than a moving piece of the same
    /// component (a static object beside the person; see the module docs).
    fn split_static_pieces(&mut self, mask: &mut Mask, state: &mut impl CandidateAccess, s: &MixtureStep) {
        let threshold = s.absorb_static_frames;
        let (width, height) = (mask.width(), mask.height());
        self.runs.clear();
        self.row_first.clear();
        for y in 0..height {
            self.row_first.push(self.runs.len());
            push_runs(mask.row(y), y, width, &mut self.runs);
        }
        self.row_first.push(self.runs.len());
        self.run_parent.clear();
        self.run_parent.extend(0..self.runs.len() as u32);
        for y in 1..height {
            let (prev, cur) =
                (self.row_first[y - 1]..self.row_first[y], self.row_first[y]..self.row_first[y + 1]);
            let mut p = prev.start;
            for c in cur {
                while p < prev.end && self.runs[p].end < self.runs[c].start {
                    p += 1;
                }
                let mut q = p;
                while q < prev.end && self.runs[q].start <= self.runs[c].end {
                    union(&mut self.run_parent, c as u32, q as u32);
                    q += 1;
                }
            }
        }
        self.pieces.clear();
        self.piece_of_root.clear();
        self.piece_of_root.resize(self.runs.len(), NONE);
        for i in 0..self.runs.len() {
            let root = find(&mut self.run_parent, i as u32) as usize;
            if self.piece_of_root[root] == NONE {
                self.piece_of_root[root] = self.pieces.len() as u32;
                self.pieces.push(Piece { comp: NONE, ..Piece::default() });
            }
            let id = self.piece_of_root[root] as usize;
            let Run { y, start, end } = self.runs[i];
            for x in start..end {
                let n = state.candidate_frames(x, y);
                let piece = &mut self.pieces[id];
                piece.fg += 1;
                piece.fresh += u32::from(n <= 1);
                piece.ready += u32::from(n >= threshold);
                if let Some(comp) = self.protected_comp_at(x, y) {
                    let piece = &mut self.pieces[id];
                    piece.comp = match piece.comp {
                        NONE => comp,
                        c if c == comp => c,
                        _ => NONE - 1,
                    };
                }
            }
        }
        self.moving_piece_fg.clear();
        self.moving_piece_fg.resize(self.comps.len(), 0);
        for piece in &self.pieces {
            if piece.comp < NONE - 1 && is_moving(piece.fg, piece.fresh) {
                let best = &mut self.moving_piece_fg[piece.comp as usize];
                *best = (*best).max(piece.fg);
            }
        }
        for i in 0..self.runs.len() {
            let root = find(&mut self.run_parent, i as u32) as usize;
            let piece = self.pieces[self.piece_of_root[root] as usize];
            let static_object = piece.comp < NONE - 1
                && !is_moving(piece.fg, piece.fresh)
                && piece.ready as f32 >= STATIC_PIECE_READY_FRACTION * piece.fg as f32
                && piece.fg < self.moving_piece_fg[piece.comp as usize];
            if !static_object {
                continue;
            }
            let Run { y, start, end } = self.runs[i];
            for x in start..end {
                if state.candidate_frames(x, y) >= threshold {
                    state.absorb(x, y, s);
                    mask.set(x, y, false);
                    self.absorbed_px += 1;
                }
            }
        }
    }

    fn guarded(&self, c: usize) -> bool {
        let id = self.label[c];
        id != NONE && {
            let comp = &self.comps[id as usize];
            comp.protected || comp.shielded
        }
    }

    fn absorb(&mut self, mask: &mut Mask, state: &mut impl CandidateAccess, s: &MixtureStep) {
        let (cw, ch) = (self.cells_w, self.cells_h);
        let (width, height) = (mask.width(), mask.height());
        for cy in 0..ch {
            for cx in 0..cw {
                let c = cy * cw + cx;
                if self.ready[c] == 0 || self.guarded(c) {
                    continue;
                }
                if self.label[c] == NONE {
                    // A sparse cell: absorbed unless it borders the person.
                    let near_person = (cy.saturating_sub(1)..(cy + 2).min(ch)).any(|ny| {
                        (cx.saturating_sub(1)..(cx + 2).min(cw)).any(|nx| self.guarded(ny * cw + nx))
                    });
                    if near_person {
                        continue;
                    }
                }
                for y in cy * CELL_PX..((cy + 1) * CELL_PX).min(height) {
                    for x in cx * CELL_PX..((cx + 1) * CELL_PX).min(width) {
                        if mask.get(x, y) && state.candidate_frames(x, y) >= s.absorb_static_frames {
                            state.absorb(x, y, s);
                            mask.set(x, y, false);
                            self.absorbed_px += 1;
                        }
                    }
                }
            }
        }
    }
}
