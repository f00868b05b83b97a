//! The checks glTF 2.0 requires of a file before its data may be read (glTF 2.0
//! specification, sections 3.6 "Binary data storage" and 3.5 "Concepts: nodes and
//! hierarchy"). The `gltf` crate's reader trusts its input: a dangling index, an accessor
//! past its buffer or a node that is its own ancestor would panic, read garbage or loop
//! forever. Everything here returns a message saying which object is wrong and how.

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
    let mut problems: Vec<String> = Vec::new();
    root.validate(root, ::gltf::json::Path::new, &mut |path, error| {
        let path = path().to_string();
        // Required extensions are checked by the loader, which knows Draco. POSITION's
        // min/max are required by the specification but never read here (tmqa computes the
        // bounds it uses); exporters that leave them out still make readable files.
        let unread_bounds = path.contains("\"POSITION\"]") && (path.ends_with(".min") || path.ends_with(".max"));
        let draco_accessor = uses_draco && error == JsonError::Missing && path.starts_with("accessors[") && path.ends_with(".bufferView");
        if (error == JsonError::Unsupported && path.starts_with("extensionsRequired")) || unread_bounds || draco_accessor {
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
        let more = if problems.len() > 1 { format!(" (and {} more problems)", problems.len() - 1) } else { String::new() };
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
            (None, None, _) => return Err(format!("invalid glTF: images[{index}] has neither a uri nor a bufferView")),
            (Some(_), Some(_), _) => return Err(format!("invalid glTF: images[{index}] has both a uri and a bufferView")),
            (None, Some(_), None) => return Err(format!("invalid glTF: images[{index}] is in a bufferView but has no mimeType")),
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
                return Err(format!("invalid glTF: node {index} is its own child (a cycle in the node hierarchy)"));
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
        let transform = node.matrix.iter().flatten().chain(node.translation.iter().flatten()).chain(node.scale.iter().flatten()).copied();
        let rotation = node.rotation.iter().flat_map(|r| r.0);
        if transform.chain(rotation).any(|v| !v.is_finite()) {
            return Err(format!("invalid glTF: node {index}'s transform is not finite"));
        }
    }
    Ok(())
}

/// Buffers hold at least their `byteLength`; buffer views lie inside their buffer.
pub(super) fn check_buffers(gltf: &Gltf, buffers: &[Vec<u8>], names: &[String]) -> Result<(), String> {
    for (buffer, data) in gltf.buffers().zip(buffers) {
        if data.len() < buffer.length() {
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
                return Err(format!("bufferView {} has byteStride {stride}; glTF allows multiples of 4 in 4..252", view.index()));
            }
        }
    }
    Ok(())
}

/// What a mesh attribute may be stored as.
pub(super) struct Layout {
    pub what: &'static str,
    pub types: &'static [(::gltf::accessor::DataType, ::gltf::accessor::Dimensions)],
}

/// An accessor a primitive reads: of an allowed type, with at least one element, its
/// elements inside its buffer view, not sparse (rare in meshes; not read here).
pub(super) fn check_accessor(accessor: &::gltf::Accessor, layout: &Layout) -> Result<(), String> {
    let (data_type, dimensions) = (accessor.data_type(), accessor.dimensions());
    let name = format!("{} accessor {}", layout.what, accessor.index());
    if !layout.types.contains(&(data_type, dimensions)) {
        return Err(format!("{name} is {data_type:?} {dimensions:?}, which glTF does not allow for {}", layout.what));
    }
    if accessor.count() == 0 {
        return Err(format!("{name} has count 0"));
    }
    if accessor.sparse().is_some() {
        return Err(format!("{name} is sparse; sparse accessors are not supported"));
    }
    let view = accessor.view().ok_or_else(|| format!("{name} has no bufferView (no data)"))?;
    let size = accessor.size();
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(format!("{name}: bufferView {} has byteStride {stride}, less than an element's {size} bytes", view.index()));
    }
    let end = (accessor.count() - 1).checked_mul(stride).and_then(|s| s.checked_add(accessor.offset() + size));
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
