//! The parallel OBJ reader: the text cut into chunks at line starts, each chunk parsed on a
//! thread of its own (positions, colours, UVs, normals, face corners, and the lines that
//! change objects and materials, with counts relative to the chunk), then the chunks joined
//! in file order (relative indices resolved by the counts before each chunk) and welded
//! straight into the mesh.
//!
//! It builds exactly the mesh that tobj's reading and `assemble` build (the same ids in the
//! same order, tobj's objects and material ids, its normals per object), and it checks what
//! the strict line scan and tobj check, in the same pass. It takes only files where that is
//! plain: every face with at least three corners of one form (`v`, `v/vt`, `v//vn` or
//! `v/vt/vn`) for the whole file, texture coordinates and normals given exactly when the
//! faces use them, every index referring to an element defined above it, every vertex with
//! three coordinates (all of them with a colour, or none), no `l` lines, every `usemtl` naming
//! something and every material library readable. Any other file, valid or not, is read by
//! tobj (`None` here), so that its mesh, its error and the message are tobj's and the scan's.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

use glam::{Vec2, Vec3};

use super::float::parse_f32;
use super::{
    first_equal, load_materials, polygon_triangles, read_library, Geometry, LineScan, WeldMap,
};
use crate::{LoadOptions, Mesh, Triangle};

/// Below this size a file is one chunk, read on the calling thread.
const PARALLEL_FROM_BYTES: usize = 1 << 20;

/// Chunks per thread: more chunks than threads, so that a thread slowed by other work on the
/// machine leaves its share to the others.
const CHUNKS_PER_THREAD: usize = 4;

/// The geometry of `text` as tobj reads it (see the module comment), or `None` where the
/// file is not one this reader takes; read in `chunks` pieces (`None`: by its size and the
/// machine's threads).
pub(super) fn read(
    path: &Path,
    text: &str,
    chunks: Option<usize>,
    options: LoadOptions,
) -> Option<Geometry> {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let count = chunks.unwrap_or(if text.len() < PARALLEL_FROM_BYTES {
        1
    } else {
        threads * CHUNKS_PER_THREAD
    });
    let mut chunks = parse_chunks(text, count, threads)?;
    let totals = join(&mut chunks)?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let objects = objects(&chunks, totals.faces, dir)?;
    if totals.faces == 0 {
        return None;
    }
    // The textures decode on a second thread while the mesh is welded (the weld's two
    // threads do not take the same time, and its last part takes one).
    let (mesh, loaded_materials) = std::thread::scope(|scope| {
        let materials =
            scope.spawn(|| load_materials(&objects.libraries, &objects.materials, options));
        let mesh = weld(&chunks, &totals, &objects);
        (
            mesh,
            materials.join().expect("loading textures does not panic"),
        )
    });
    Some(Geometry {
        mesh,
        loaded_materials: Some(loaded_materials),
        libraries: objects.libraries,
        materials: objects.materials,
        scan: LineScan {
            usemtl: objects.usemtl,
            // Faces of one form throughout: no material mixes faces with and without UVs.
            uv_faces: HashMap::new(),
        },
        objects_without_uvs: if totals.form.uv {
            Vec::new()
        } else {
            objects
                .runs
                .iter()
                .filter(|run| run.faces.start < run.faces.end)
                .map(|run| run.material)
                .collect()
        },
    })
}

/// Which of `v/vt/vn` a face corner gives (the position always).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Form {
    uv: bool,
    normal: bool,
}

/// The element streams a corner indexes, in `v/vt/vn` order.
const STREAMS: usize = 3;

/// What one chunk holds, counted from the chunk's start.
#[derive(Default)]
struct Chunk<'a> {
    positions: Vec<[f32; 3]>,
    /// The `r g b` of `v x y z r g b` lines, as written (sRGB).
    colours: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    normals: Vec<[f32; 3]>,
    /// Each face corner's `v`, `vt` and `vn` as 0-based indices into the whole file's
    /// elements (0 where the form has none); a negative index is resolved by [`join`].
    corners: Vec<[u32; STREAMS]>,
    /// Corners of each face.
    arities: Vec<u32>,
    form: Option<Form>,
    /// `o`, `g`, `usemtl` and `mtllib` lines.
    events: Vec<Event<'a>>,
    /// Line ends (`\n`) in the chunk.
    lines: usize,
    /// Per stream, the most that a positive index exceeds the chunk's own count of that
    /// stream at its line: the index refers to an element above it when this is at most the
    /// count before the chunk.
    reach: [i64; STREAMS],
    /// Negative indices: (corner, stream, the index plus the chunk's count at its line).
    relative: Vec<(usize, usize, i64)>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum EventKind {
    /// `o` or `g`: tobj starts a new object.
    Group,
    Usemtl,
    Mtllib,
}

struct Event<'a> {
    kind: EventKind,
    /// The line, without its line end.
    line: &'a str,
    /// 0-based line number in the chunk.
    line_number: usize,
    /// Faces of the chunk above this line.
    faces_before: usize,
}

/// Parses `text` in `count` chunks on up to `threads` threads; `None` as soon as one chunk
/// is not one this reader takes.
fn parse_chunks(text: &str, count: usize, threads: usize) -> Option<Vec<Chunk<'_>>> {
    let pieces = split_at_lines(text, count.max(1));
    if pieces.len() == 1 || threads == 1 {
        return pieces.into_iter().map(parse_chunk).collect();
    }
    let slots: Vec<OnceLock<Option<Chunk>>> = pieces.iter().map(|_| OnceLock::new()).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.min(pieces.len()) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(piece) = pieces.get(i) else { break };
                let chunk = parse_chunk(piece);
                let failed = chunk.is_none();
                let _ = slots[i].set(chunk);
                if failed {
                    // The file goes to tobj: the other chunks need not be read.
                    next.store(pieces.len(), Ordering::Relaxed);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|slot| slot.into_inner().flatten())
        .collect()
}

/// `text` cut into at most `count` pieces of about equal size, each ending at a line end
/// (the last at the end of the text).
fn split_at_lines(text: &str, count: usize) -> Vec<&str> {
    let bytes = text.as_bytes();
    let mut pieces = Vec::with_capacity(count);
    let mut start = 0;
    for k in 1..=count {
        let target = (text.len() * k / count).max(start);
        let end = if k == count {
            text.len()
        } else {
            bytes[target..]
                .iter()
                .position(|&b| b == b'\n')
                .map_or(text.len(), |i| target + i + 1)
        };
        if end > start {
            pieces.push(&text[start..end]);
        }
        start = end;
    }
    if pieces.is_empty() {
        pieces.push(text);
    }
    pieces
}

/// The whitespace of `str::split_whitespace` within a line (ASCII: the reader turns to
/// `split_whitespace` itself on a line whose keyword is not ASCII).
fn is_blank(byte: u8) -> bool {
    matches!(byte, b' ' | b'\t' | b'\r' | 0x0b | 0x0c)
}

/// A position in a chunk's bytes.
struct Cursor<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Cursor<'a> {
    /// The next whitespace-separated word of the line (empty at its end).
    fn word(&mut self) -> &'a [u8] {
        while self.at < self.bytes.len() && is_blank(self.bytes[self.at]) {
            self.at += 1;
        }
        let start = self.at;
        while self.at < self.bytes.len()
            && !is_blank(self.bytes[self.at])
            && self.bytes[self.at] != b'\n'
        {
            self.at += 1;
        }
        &self.bytes[start..self.at]
    }

    /// Whether only whitespace is left on the line.
    fn at_line_end(&mut self) -> bool {
        while self.at < self.bytes.len() && is_blank(self.bytes[self.at]) {
            self.at += 1;
        }
        self.at == self.bytes.len() || self.bytes[self.at] == b'\n'
    }

    /// Moves to the end of the line (its `\n` or the end of the chunk).
    fn skip_line(&mut self) {
        self.at += self.bytes[self.at..]
            .iter()
            .position(|&b| b == b'\n')
            .unwrap_or(self.bytes.len() - self.at);
    }

    /// The next word as a number, as tobj reads it.
    fn number(&mut self) -> Option<f32> {
        let word = self.word();
        if word.is_empty() {
            return None;
        }
        parse_f32(word)
    }

    fn numbers<const N: usize>(&mut self) -> Option<[f32; N]> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = self.number()?;
        }
        Some(out)
    }
}

/// One chunk's elements, faces and events, or `None` where the chunk holds what this reader
/// does not take.
fn parse_chunk(text: &str) -> Option<Chunk<'_>> {
    let bytes = text.as_bytes();
    let mut chunk = Chunk {
        reach: [i64::MIN; STREAMS],
        ..Chunk::default()
    };
    let mut cursor = Cursor { bytes, at: 0 };
    while cursor.at < bytes.len() {
        let line_start = cursor.at;
        let keyword = cursor.word();
        match keyword {
            b"v" => {
                chunk.positions.push(cursor.numbers::<3>()?);
                if !cursor.at_line_end() {
                    // `v x y z r g b`: the scan's rule (every component a number from 0 to 1)
                    // and tobj's (exactly three more numbers).
                    let colour = cursor.numbers::<3>()?;
                    if !colour.iter().all(|c| (0.0..=1.0).contains(c)) || !cursor.at_line_end() {
                        return None;
                    }
                    chunk.colours.push(colour);
                }
            }
            // tobj reads the first two (three) numbers and ignores the rest of the line.
            b"vt" => {
                chunk.uvs.push(cursor.numbers::<2>()?);
                cursor.skip_line();
            }
            b"vn" => {
                chunk.normals.push(cursor.numbers::<3>()?);
                cursor.skip_line();
            }
            b"f" => parse_face(&mut cursor, &mut chunk)?,
            b"o" | b"g" | b"usemtl" | b"mtllib" => {
                let kind = match keyword {
                    b"usemtl" => EventKind::Usemtl,
                    b"mtllib" => EventKind::Mtllib,
                    _ => EventKind::Group,
                };
                cursor.skip_line();
                push_event(&mut chunk, kind, &text[line_start..cursor.at]);
            }
            // tobj makes faces of `l` lines of three or more vertices.
            b"l" => return None,
            _ if !keyword.is_ascii() => {
                // A keyword that may end in a non-ASCII space: the line as
                // `split_whitespace` splits it, as tobj and the scan do.
                cursor.skip_line();
                let line = &text[line_start..cursor.at];
                match line.split_whitespace().next() {
                    Some("v" | "vt" | "vn" | "f" | "l") => return None,
                    Some("o" | "g") => push_event(&mut chunk, EventKind::Group, line),
                    Some("usemtl") => push_event(&mut chunk, EventKind::Usemtl, line),
                    Some("mtllib") => push_event(&mut chunk, EventKind::Mtllib, line),
                    _ => {}
                }
            }
            _ => cursor.skip_line(),
        }
        if !cursor.at_line_end() {
            return None;
        }
        if cursor.at < bytes.len() {
            chunk.lines += 1;
            cursor.at += 1;
        }
    }
    // One colour per vertex or none (the scan's rule).
    if !chunk.colours.is_empty() && chunk.colours.len() != chunk.positions.len() {
        return None;
    }
    Some(chunk)
}

fn push_event<'a>(chunk: &mut Chunk<'a>, kind: EventKind, line: &'a str) {
    chunk.events.push(Event {
        kind,
        line: line.strip_suffix('\r').unwrap_or(line),
        line_number: chunk.lines,
        faces_before: chunk.arities.len(),
    });
}

/// One `f` line (after its keyword).
fn parse_face(cursor: &mut Cursor, chunk: &mut Chunk) -> Option<()> {
    let counts = [chunk.positions.len(), chunk.uvs.len(), chunk.normals.len()].map(|n| n as i64);
    let mut arity = 0u32;
    loop {
        let (indices, form) = match plain_corner(cursor) {
            Some(corner) => corner,
            None => {
                let word = cursor.word();
                if word.is_empty() {
                    break;
                }
                parse_corner(word)?
            }
        };
        if *chunk.form.get_or_insert(form) != form {
            return None;
        }
        let mut corner = [0u32; STREAMS];
        for (stream, index) in indices.into_iter().enumerate() {
            match index {
                None => {}
                Some(0) => return None,
                Some(x) if x > 0 => {
                    chunk.reach[stream] = chunk.reach[stream].max(x - counts[stream]);
                    corner[stream] = u32::try_from(x - 1).ok()?;
                }
                Some(x) => chunk
                    .relative
                    .push((chunk.corners.len(), stream, counts[stream] + x)),
            }
        }
        chunk.corners.push(corner);
        arity += 1;
    }
    if arity < 3 {
        return None;
    }
    chunk.arities.push(arity);
    Some(())
}

/// The next corner where it is written with unsigned indices only (as most files write
/// them), read straight from the text: what [`parse_corner`] reads of its word. `None`, with
/// the cursor where it was (past any blanks), for anything else.
fn plain_corner(cursor: &mut Cursor) -> Option<([Option<i64>; STREAMS], Form)> {
    while cursor.at < cursor.bytes.len() && is_blank(cursor.bytes[cursor.at]) {
        cursor.at += 1;
    }
    let bytes = cursor.bytes;
    let mut at = cursor.at;
    let position = unsigned_index(bytes, &mut at)?;
    let (mut uv, mut normal) = (None, None);
    if bytes.get(at) == Some(&b'/') {
        at += 1;
        if bytes.get(at) != Some(&b'/') {
            uv = Some(unsigned_index(bytes, &mut at)?);
        }
        if bytes.get(at) == Some(&b'/') {
            at += 1;
            normal = Some(unsigned_index(bytes, &mut at)?);
        }
    }
    // The corner must end its word.
    if bytes.get(at).is_some_and(|&b| !is_blank(b) && b != b'\n') {
        return None;
    }
    cursor.at = at;
    let form = Form {
        uv: uv.is_some(),
        normal: normal.is_some(),
    };
    Some(([Some(position), uv, normal], form))
}

/// The digits at `at` (1 to 18, as [`parse_index`] reads them) as a number, `at` moved past
/// them.
#[inline]
fn unsigned_index(bytes: &[u8], at: &mut usize) -> Option<i64> {
    let start = *at;
    let mut value = 0i64;
    while let Some(&d) = bytes.get(*at).filter(|d| d.is_ascii_digit()) {
        value = value * 10 + i64::from(d - b'0');
        *at += 1;
        if *at - start > 18 {
            return None;
        }
    }
    (*at > start).then_some(value)
}

/// A corner `v`, `v/vt`, `v//vn` or `v/vt/vn`: its indices as written and its form.
fn parse_corner(word: &[u8]) -> Option<([Option<i64>; STREAMS], Form)> {
    let mut parts = word.split(|&b| b == b'/');
    let position = parse_index(parts.next()?)?;
    let uv = parts.next();
    let normal = parts.next();
    if parts.next().is_some() {
        return None;
    }
    let uv = match uv {
        // `v/` is a cut-off corner, `v//vn` has none.
        Some([]) if normal.is_some() => None,
        Some(part) => Some(parse_index(part)?),
        None => None,
    };
    let normal = match normal {
        Some(part) => Some(parse_index(part)?),
        None => None,
    };
    let form = Form {
        uv: uv.is_some(),
        normal: normal.is_some(),
    };
    Some(([Some(position), uv, normal], form))
}

/// An index as tobj (`isize`) and the scan (`i64`) read it; `None` for what is not one, or
/// is too large to refer to anything.
fn parse_index(text: &[u8]) -> Option<i64> {
    let (negative, digits) = match text.first()? {
        b'-' => (true, &text[1..]),
        b'+' => (false, &text[1..]),
        _ => (false, text),
    };
    if digits.is_empty() || digits.len() > 18 {
        return None;
    }
    let mut value = 0i64;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        value = value * 10 + i64::from(d - b'0');
    }
    Some(if negative { -value } else { value })
}

/// The whole file's counts.
struct Totals {
    positions: usize,
    uvs: usize,
    normals: usize,
    faces: usize,
    form: Form,
}

/// Resolves every chunk's indices against the counts before it; `None` where an index
/// refers to nothing above it, the faces' forms differ between chunks, or streams are given
/// that the faces do not use (tobj's readings of those differ from the plain one).
fn join(chunks: &mut [Chunk]) -> Option<Totals> {
    let form = chunks.iter().find_map(|c| c.form)?;
    let mut before = [0usize; STREAMS];
    let mut faces = 0;
    let (mut coloured, mut plain) = (false, false);
    for chunk in chunks.iter_mut() {
        if chunk.form.is_some_and(|f| f != form) {
            return None;
        }
        if chunk
            .reach
            .iter()
            .zip(before)
            .any(|(&reach, count)| reach > count as i64)
        {
            return None;
        }
        for &(corner, stream, from_chunk) in &chunk.relative {
            let index = u32::try_from(before[stream] as i64 + from_chunk).ok()?;
            chunk.corners[corner][stream] = index;
        }
        if !chunk.positions.is_empty() {
            coloured |= !chunk.colours.is_empty();
            plain |= chunk.colours.is_empty();
        }
        before[0] += chunk.positions.len();
        before[1] += chunk.uvs.len();
        before[2] += chunk.normals.len();
        faces += chunk.arities.len();
    }
    let [positions, uvs, normals] = before;
    if (coloured && plain) || (uvs > 0) != form.uv || (normals > 0) != form.normal {
        return None;
    }
    Some(Totals {
        positions,
        uvs,
        normals,
        faces,
        form,
    })
}

/// A run of faces that tobj makes one object of.
struct Run {
    faces: std::ops::Range<usize>,
    /// tobj's material id.
    material: Option<usize>,
}

/// The objects and materials as tobj's parse makes them, from the event lines in file order.
struct Objects {
    runs: Vec<Run>,
    libraries: Vec<(PathBuf, usize)>,
    materials: Vec<tobj::Material>,
    /// Each `usemtl`'s material name as the scan reads it, and its line.
    usemtl: Vec<(String, usize)>,
}

/// tobj's objects: a new one at `o` or `g`, and at a `usemtl` that changes the material,
/// when the current one has faces; and one more at the end of the file (which is empty when
/// such a line follows the last face). Material libraries are read where their `mtllib`
/// line is, and a `usemtl` finds the materials read above it. `None` where a library cannot
/// be read or a `usemtl` names nothing (tobj's and the library's errors).
fn objects(chunks: &[Chunk], faces: usize, dir: &Path) -> Option<Objects> {
    let mut objects = Objects {
        runs: Vec::new(),
        libraries: Vec::new(),
        materials: Vec::new(),
        usemtl: Vec::new(),
    };
    let mut names: HashMap<String, usize> = HashMap::new();
    let mut material = None;
    let mut start = 0;
    let (mut faces_before, mut lines_before) = (0, 0);
    for chunk in chunks {
        for event in &chunk.events {
            let face = faces_before + event.faces_before;
            // tobj's reading of the name (the text after the first space); the scan's differs
            // on a line that starts with a space.
            let name = event.line.split_once(' ').unwrap_or_default().1.trim();
            let new_material = match event.kind {
                EventKind::Mtllib => {
                    let mtl_path = dir.join(name);
                    let (library, library_names) = read_library(&mtl_path).ok()?;
                    let offset = objects.materials.len();
                    objects.libraries.push((mtl_path, library.len()));
                    objects.materials.extend(library);
                    names.extend(library_names.into_iter().map(|(n, i)| (n, i + offset)));
                    continue;
                }
                EventKind::Usemtl => {
                    if name.is_empty() {
                        return None;
                    }
                    let scan_name = event.line.trim_start()["usemtl".len()..].trim();
                    objects
                        .usemtl
                        .push((scan_name.to_string(), lines_before + event.line_number + 1));
                    names.get(name).copied()
                }
                EventKind::Group => material,
            };
            let new_object = event.kind == EventKind::Group || new_material != material;
            if new_object && face > start {
                objects.runs.push(Run {
                    faces: start..face,
                    material,
                });
                start = face;
            }
            material = new_material;
        }
        faces_before += chunk.arities.len();
        lines_before += chunk.lines;
    }
    objects.runs.push(Run {
        faces: start..faces,
        material,
    });
    Some(objects)
}

/// The mesh `assemble` makes of tobj's objects: positions (with their colours) and UVs
/// welded by value in the order faces first use them, each object's normals in the order its
/// faces first use them, polygons cut by [`polygon_triangles`].
///
/// Each stream's ids depend only on that stream's corners, so positions are welded on one
/// thread while UVs and normals are on another; the triangles are then made of the ids.
fn weld(chunks: &[Chunk], totals: &Totals, objects: &Objects) -> Mesh {
    // tobj gives an object no normals when it has no faces, and `assemble` then computes all.
    let file_normals =
        totals.form.normal && objects.runs.iter().all(|r| r.faces.start < r.faces.end);
    let ((positions, colours, position_ids), (uvs, normals, uv_normal_ids)) =
        std::thread::scope(|scope| {
            let others = scope.spawn(|| {
                let (uvs, uv_ids) = weld_uvs(chunks, totals);
                let (normals, normal_ids) = if file_normals {
                    object_normals(chunks, totals, objects)
                } else {
                    (Vec::new(), Vec::new())
                };
                (uvs, normals, (uv_ids, normal_ids))
            });
            let positions = weld_positions(chunks, totals);
            (positions, others.join().expect("welding does not panic"))
        });
    let (uv_ids, normal_ids) = uv_normal_ids;
    let mut mesh = Mesh {
        positions,
        colors: colours,
        uvs,
        normals,
        ..Mesh::default()
    };
    mesh.triangles.reserve(totals.faces);
    let mut runs = objects.runs.iter().peekable();
    let (mut face, mut first) = (0usize, 0usize);
    for &arity in chunks.iter().flat_map(|c| c.arities.iter()) {
        while runs.peek().is_some_and(|r| r.faces.end <= face) {
            runs.next();
        }
        let run = runs.peek().expect("every face is in a run");
        let material = run.material.map_or(u32::MAX, |id| id as u32);
        let id = |stream: &[u32], c: usize| stream.get(first + c).copied().unwrap_or(0);
        let mut push = |corner: [usize; 3]| {
            mesh.triangles.push(Triangle {
                position: corner.map(|c| position_ids[first + c]),
                uv: corner.map(|c| id(&uv_ids, c)),
                normal: corner.map(|c| id(&normal_ids, c)),
                material,
            })
        };
        if arity == 3 {
            push([0, 1, 2]);
        } else {
            polygon_triangles(arity as usize).into_iter().for_each(push);
        }
        first += arity as usize;
        face += 1;
    }
    if !file_normals {
        mesh.compute_smooth_normals();
    }
    mesh
}

/// The welded positions and their colours (linear), and each corner's position id.
fn weld_positions(chunks: &[Chunk], totals: &Totals) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let file: Vec<[f32; 3]> = chunks
        .iter()
        .flat_map(|c| c.positions.iter().copied())
        .collect();
    let file_linear: Vec<Vec3> = chunks
        .iter()
        .flat_map(|c| c.colours.iter())
        .map(|&c| Vec3::from_array(c).map(crate::srgb_to_linear))
        .collect();
    let key = |p: usize| {
        let colour = file_linear.get(p).copied().unwrap_or(Vec3::ZERO);
        (
            file[p].map(f32::to_bits),
            colour.to_array().map(f32::to_bits),
        )
    };
    let first_equal = first_equal(totals.positions, key);
    let (mut positions, mut linear) = (Vec::new(), Vec::new());
    // Welded id of each first equal file position, once used (u32::MAX: not yet).
    let mut id_of = vec![u32::MAX; totals.positions];
    let corner_ids = per_corner(chunks, 0, |index| {
        let p = first_equal[index] as usize;
        if id_of[p] == u32::MAX {
            id_of[p] = positions.len() as u32;
            positions.push(Vec3::from_array(file[p]));
            linear.extend(file_linear.get(p));
        }
        id_of[p]
    });
    (positions, linear, corner_ids)
}

/// The welded UVs and each corner's UV id; faces without UVs all get (0, 0), as `assemble`
/// gives them.
fn weld_uvs(chunks: &[Chunk], totals: &Totals) -> (Vec<Vec2>, Vec<u32>) {
    if !totals.form.uv {
        return (vec![Vec2::ZERO], Vec::new());
    }
    let file: Vec<[f32; 2]> = chunks.iter().flat_map(|c| c.uvs.iter().copied()).collect();
    let mut uvs = Vec::new();
    let mut id_of = vec![u32::MAX; totals.uvs];
    let mut ids: WeldMap<[u32; 2]> = WeldMap::default();
    let corner_ids = per_corner(chunks, 1, |t| {
        if id_of[t] == u32::MAX {
            let st = file[t];
            id_of[t] = *ids.entry(st.map(f32::to_bits)).or_insert_with(|| {
                uvs.push(Vec2::from_array(st));
                uvs.len() as u32 - 1
            });
        }
        id_of[t]
    });
    (uvs, corner_ids)
}

/// `id` of each corner's index into `stream` (0: positions, 1: UVs), in file order.
fn per_corner(chunks: &[Chunk], stream: usize, mut id: impl FnMut(usize) -> u32) -> Vec<u32> {
    let mut ids = Vec::with_capacity(chunks.iter().map(|c| c.corners.len()).sum());
    for chunk in chunks {
        ids.extend(
            chunk
                .corners
                .iter()
                .map(|corner| id(corner[stream] as usize)),
        );
    }
    ids
}

/// Each object's normals (normalized) in the order its faces first use them, one list after
/// the other, and each corner's normal id.
fn object_normals(chunks: &[Chunk], totals: &Totals, objects: &Objects) -> (Vec<Vec3>, Vec<u32>) {
    let file: Vec<[f32; 3]> = chunks
        .iter()
        .flat_map(|c| c.normals.iter().copied())
        .collect();
    let mut normals = Vec::new();
    // The object (its index plus one) whose list holds each file normal, and where.
    let mut id_of = vec![(0u32, 0u32); totals.normals];
    let mut corner_ids = Vec::new();
    let mut runs = objects.runs.iter().enumerate().peekable();
    let mut face = 0usize;
    for chunk in chunks {
        let mut corners = chunk.corners.iter();
        for &arity in &chunk.arities {
            while runs.peek().is_some_and(|(_, r)| r.faces.end <= face) {
                runs.next();
            }
            let object = runs.peek().expect("every face is in a run").0 as u32 + 1;
            for corner in corners.by_ref().take(arity as usize) {
                let n = corner[2] as usize;
                if id_of[n].0 != object {
                    id_of[n] = (object, normals.len() as u32);
                    normals.push(Vec3::from_array(file[n]).normalize_or(Vec3::Z));
                }
                corner_ids.push(id_of[n].1);
            }
            face += 1;
        }
    }
    (normals, corner_ids)
}

#[cfg(test)]
mod tests;
