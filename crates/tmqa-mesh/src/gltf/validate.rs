//! The checks glTF 2.0 requires of a file before its data may be read (glTF 2.0
//! specification, sections 3.6 "Binary data storage" and 3.5 "Concepts: nodes and
//! hierarchy"). The `gltf` crate's reader trusts its input: a dangling index, an accessor
//! past its buffer or a node that is its own ancestor would panic, read garbage or loop
//! forever. Everything here returns a message saying which object is wrong and how.

use ::gltf::accessor::DataType;
use ::gltf::json::validation::{Error as JsonError, Validate};
use ::gltf::Gltf;

/// The JSON-level rules (every index in bounds, every enum a known value, required fields
/// present) and the node hierarchy (disjoint trees: no cycles, no node with two parents).
pub(super) fn check_document(gltf: &Gltf, draco_extension: &str) -> Result<(), String> {
    let root = gltf.document.as_json();
    check_position_accessors(root)?;
    // Draco-compressed primitives' accessors have no bufferView (their data is in the
    // extension's); `read_primitive` checks every accessor it reads from a bufferView.
    let uses_draco = root.extensions_used.iter().any(|e| e == draco_extension);
    // A texture whose image an extension names may leave out its core `source`; the loader
    // checks the extension's index when it reads the image.
    let extension_sources: Vec<String> = (root.textures.iter().enumerate())
        .filter(|(_, t)| super::extensions::has_extension_image(t))
        .map(|(i, _)| format!("textures[{i}].source"))
        .collect();
    let mut problems: Vec<String> = Vec::new();
    root.validate(root, ::gltf::json::Path::new, &mut |path, error| {
        let path = path().to_string();
        // Required extensions are checked by the loader, which knows Draco. POSITION's
        // min/max are required by the specification but never read here (tmqa computes the
        // bounds it uses); exporters that leave them out still make readable files.
        let unread_bounds =
            path.contains("\"POSITION\"]") && (path.ends_with(".min") || path.ends_with(".max"));
        let draco_accessor = uses_draco
            && error == JsonError::Missing
            && path.starts_with("accessors[")
            && path.ends_with(".bufferView");
        let extension_source = error == JsonError::Missing && extension_sources.contains(&path);
        if (error == JsonError::Unsupported && path.starts_with("extensionsRequired"))
            || unread_bounds
            || draco_accessor
            || extension_source
        {
            return;
        }
        let what = match error {
            JsonError::IndexOutOfBounds => "refers to an object that does not exist",
            JsonError::Invalid => "has an invalid value",
            JsonError::Missing => "is missing",
            JsonError::Oversize => "is larger than this machine can address",
            JsonError::Unsupported => "is not supported",
        };
        problems.push(format!("{path} {what}"));
    });
    if let Some(first) = problems.first() {
        let more = if problems.len() > 1 {
            format!(" (and {} more problems)", problems.len() - 1)
        } else {
            String::new()
        };
        return Err(format!("invalid glTF: {first}{more}"));
    }
    check_images(root)?;
    check_hierarchy(root)
}

/// An image has a `uri` or a `bufferView`, and a `mimeType` with a `bufferView` (glTF 2.0,
/// section 5.18); the crate's reader unwraps both.
fn check_images(root: &::gltf::json::Root) -> Result<(), String> {
    for (index, image) in root.images.iter().enumerate() {
        match (&image.uri, &image.buffer_view, &image.mime_type) {
            (Some(_), None, _) | (None, Some(_), Some(_)) => {}
            (None, None, _) => {
                return Err(format!(
                    "invalid glTF: images[{index}] has neither a uri nor a bufferView"
                ))
            }
            (Some(_), Some(_), _) => {
                return Err(format!(
                    "invalid glTF: images[{index}] has both a uri and a bufferView"
                ))
            }
            (None, Some(_), None) => {
                return Err(format!(
                    "invalid glTF: images[{index}] is in a bufferView but has no mimeType"
                ))
            }
        }
    }
    Ok(())
}

/// The one index the crate's validator uses before checking it (gltf-json 1.4.1 indexes
/// `accessors` with a primitive's POSITION while checking its min and max, and panics when
/// it dangles): checked first.
fn check_position_accessors(root: &::gltf::json::Root) -> Result<(), String> {
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            for (semantic, accessor) in &primitive.attributes {
                if accessor.value() >= root.accessors.len() {
                    let name = match semantic {
                        ::gltf::json::validation::Checked::Valid(s) => s.to_string(),
                        ::gltf::json::validation::Checked::Invalid => "an attribute".into(),
                    };
                    return Err(format!(
                        "invalid glTF: meshes[{m}].primitives[{p}].attributes {name} refers to accessor {} that does not exist ({} accessors)",
                        accessor.value(),
                        root.accessors.len()
                    ));
                }
            }
        }
    }
    Ok(())
}

fn check_hierarchy(root: &::gltf::json::Root) -> Result<(), String> {
    let mut parent: Vec<Option<usize>> = vec![None; root.nodes.len()];
    for (index, node) in root.nodes.iter().enumerate() {
        for child in node.children.iter().flatten() {
            let child = child.value();
            if child == index {
                return Err(format!(
                    "invalid glTF: node {index} is its own child (a cycle in the node hierarchy)"
                ));
            }
            if let Some(other) = parent[child].replace(index) {
                return Err(format!("invalid glTF: node {child} is a child of both node {other} and node {index}; nodes must form trees"));
            }
        }
    }
    // With at most one parent each, a cycle is a chain of parents that comes back.
    for start in 0..root.nodes.len() {
        let mut node = start;
        for _ in 0..root.nodes.len() {
            match parent[node] {
                Some(p) if p == start => return Err(format!("invalid glTF: node {start} is its own ancestor (a cycle in the node hierarchy)")),
                Some(p) => node = p,
                None => break,
            }
        }
    }
    for (index, node) in root.nodes.iter().enumerate() {
        let transform = node
            .matrix
            .iter()
            .flatten()
            .chain(node.translation.iter().flatten())
            .chain(node.scale.iter().flatten())
            .copied();
        let rotation = node.rotation.iter().flat_map(|r| r.0);
        if transform.chain(rotation).any(|v| !v.is_finite()) {
            return Err(format!(
                "invalid glTF: node {index}'s transform is not finite"
            ));
        }
    }
    Ok(())
}

/// Buffers hold at least their `byteLength`; buffer views lie inside their buffer.
pub(super) fn check_buffers(
    gltf: &Gltf,
    buffers: &[Vec<u8>],
    names: &[String],
) -> Result<(), String> {
    for (buffer, data) in gltf.buffers().zip(buffers) {
        if data.len() < buffer.length() && !super::meshopt::is_fallback(&buffer) {
            return Err(format!(
                "buffer {} ({}) has {} bytes, but its byteLength is {}",
                buffer.index(),
                names[buffer.index()],
                data.len(),
                buffer.length()
            ));
        }
    }
    for view in gltf.views() {
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > view.buffer().length()) {
            return Err(format!(
                "bufferView {} (bytes {}..{}) lies outside buffer {} of {} bytes",
                view.index(),
                view.offset(),
                view.offset().saturating_add(view.length()),
                view.buffer().index(),
                view.buffer().length()
            ));
        }
        if let Some(stride) = view.stride() {
            if !(4..=252).contains(&stride) || stride % 4 != 0 {
                return Err(format!(
                    "bufferView {} has byteStride {stride}; glTF allows multiples of 4 in 4..252",
                    view.index()
                ));
            }
        }
    }
    Ok(())
}

/// Whether an integer component type must be normalized.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Normalized {
    Yes,
    No,
    Either,
}

/// What a mesh attribute may be stored as: its element type, the component types glTF 2.0
/// allows, and those `KHR_mesh_quantization` adds.
pub(super) struct Layout {
    pub what: &'static str,
    pub dimensions: ::gltf::accessor::Dimensions,
    pub core: &'static [(::gltf::accessor::DataType, Normalized)],
    pub quantized: &'static [(::gltf::accessor::DataType, Normalized)],
}

impl Layout {
    pub const POSITION: Layout = Layout {
        what: "POSITION",
        dimensions: ::gltf::accessor::Dimensions::Vec3,
        core: &[(DataType::F32, Normalized::Either)],
        quantized: &[
            (DataType::I8, Normalized::Either),
            (DataType::U8, Normalized::Either),
            (DataType::I16, Normalized::Either),
            (DataType::U16, Normalized::Either),
        ],
    };
    pub const INDICES: Layout = Layout {
        what: "indices",
        dimensions: ::gltf::accessor::Dimensions::Scalar,
        core: &[
            (DataType::U8, Normalized::No),
            (DataType::U16, Normalized::No),
            (DataType::U32, Normalized::No),
        ],
        quantized: &[],
    };

    /// COLOR_0 as RGB or RGBA (glTF 2.0, section 3.7.2.1: float or normalized unsigned
    /// byte / short; KHR_mesh_quantization adds nothing for colours).
    pub fn colour(dimensions: ::gltf::accessor::Dimensions) -> Layout {
        Layout {
            what: "COLOR_0",
            dimensions: match dimensions {
                ::gltf::accessor::Dimensions::Vec4 => dimensions,
                _ => ::gltf::accessor::Dimensions::Vec3,
            },
            core: &[
                (DataType::F32, Normalized::No),
                (DataType::U8, Normalized::Yes),
                (DataType::U16, Normalized::Yes),
            ],
            quantized: &[],
        }
    }

    pub fn texcoord(set: u32) -> Layout {
        const NAMES: [&str; 4] = ["TEXCOORD_0", "TEXCOORD_1", "TEXCOORD_2", "TEXCOORD_3"];
        Layout {
            what: NAMES.get(set as usize).copied().unwrap_or("TEXCOORD_n"),
            dimensions: ::gltf::accessor::Dimensions::Vec2,
            core: &[
                (DataType::F32, Normalized::Either),
                (DataType::U8, Normalized::Yes),
                (DataType::U16, Normalized::Yes),
            ],
            quantized: &[
                (DataType::I8, Normalized::Either),
                (DataType::I16, Normalized::Either),
                (DataType::U8, Normalized::No),
                (DataType::U16, Normalized::No),
            ],
        }
    }
}

/// Largest element count of an accessor with no bufferView (all zeros but for its sparse
/// substitutions): its size is then not bounded by any data in the file.
const MAX_VIEWLESS_COUNT: usize = 1 << 26;

/// An accessor a primitive reads: of an allowed type (the quantized ones only when the file
/// declares `KHR_mesh_quantization`), with at least one element, its elements inside its
/// buffer view (sparse substitutions are bounds-checked as they are read).
pub(super) fn check_accessor(
    accessor: &::gltf::Accessor,
    layout: &Layout,
    quantized: bool,
) -> Result<(), String> {
    let (data_type, dimensions, normalized) = (
        accessor.data_type(),
        accessor.dimensions(),
        accessor.normalized(),
    );
    let name = format!("{} accessor {}", layout.what, accessor.index());
    let fits = |types: &[(DataType, Normalized)]| {
        types.iter().any(|&(t, n)| {
            t == data_type && (n == Normalized::Either || (n == Normalized::Yes) == normalized)
        })
    };
    let described = format!(
        "{data_type:?} {dimensions:?}{}",
        if normalized { " normalized" } else { "" }
    );
    if dimensions != layout.dimensions
        || !(fits(layout.core) || quantized && fits(layout.quantized))
    {
        let only_quantized = if dimensions == layout.dimensions && fits(layout.quantized) {
            " without KHR_mesh_quantization"
        } else {
            ""
        };
        return Err(format!(
            "{name} is {described}, which glTF does not allow for {}{only_quantized}",
            layout.what
        ));
    }
    if accessor.count() == 0 {
        return Err(format!("{name} has count 0"));
    }
    let Some(view) = accessor.view() else {
        if accessor.sparse().is_none() {
            return Err(format!("{name} has no bufferView (no data)"));
        }
        if accessor.count() > MAX_VIEWLESS_COUNT {
            return Err(format!(
                "{name} has no bufferView and {} elements, more than the {MAX_VIEWLESS_COUNT} read",
                accessor.count()
            ));
        }
        return Ok(());
    };
    let size = accessor.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!(
            "{name}: bufferView {} has byteStride {stride}, less than an element's {size} bytes",
            view.index()
        ));
    }
    let end = (accessor.count() - 1)
        .checked_mul(stride)
        .and_then(|s| s.checked_add(accessor.offset() + size));
    if end.is_none_or(|end| end > view.length()) {
        return Err(format!(
            "{name}: {} elements from byte {} run past the end of bufferView {} ({} bytes)",
            accessor.count(),
            accessor.offset(),
            view.index(),
            view.length()
        ));
    }
    Ok(())
}
