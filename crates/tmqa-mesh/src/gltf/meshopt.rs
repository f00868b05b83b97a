//! Buffer views compressed by `EXT_meshopt_compression` or `KHR_meshopt_compression`
//! (what gltfpack `-cc` and gltf-transform `meshopt` write), decoded by meshoptimizer's own
//! decoder (the `meshopt` crate) with the view's filter applied. Every argument the C++
//! decoder asserts on is checked here first: a bad file is an error, never an abort.

use std::collections::HashMap;

pub(super) const EXTENSIONS: [&str; 2] = ["EXT_meshopt_compression", "KHR_meshopt_compression"];

/// Whether a buffer is a meshopt fallback (a placeholder with no data, every view of it
/// compressed into another buffer).
pub(super) fn is_fallback(buffer: &::gltf::Buffer) -> bool {
    EXTENSIONS.iter().any(|e| {
        buffer
            .extension_value(e)
            .and_then(|v| v.get("fallback"))
            .and_then(|f| f.as_bool())
            == Some(true)
    })
}

/// The decoded bytes of every compressed buffer view, by view index.
pub(super) fn decode_views(
    gltf: &::gltf::Gltf,
    buffers: &[Vec<u8>],
) -> Result<HashMap<usize, Vec<u8>>, String> {
    let mut decoded = HashMap::new();
    for view in gltf.views() {
        let Some((extension, value)) = EXTENSIONS
            .iter()
            .find_map(|e| view.extension_value(e).map(|v| (*e, v)))
        else {
            continue;
        };
        let name = format!("bufferView {} ({extension})", view.index());
        decoded.insert(
            view.index(),
            decode_view(value, view.length(), buffers).map_err(|e| format!("{name}: {e}"))?,
        );
    }
    Ok(decoded)
}

fn decode_view(
    extension: &::gltf::json::Value,
    view_length: usize,
    buffers: &[Vec<u8>],
) -> Result<Vec<u8>, String> {
    let number = |field: &str| {
        extension
            .get(field)
            .and_then(|v| v.as_u64())
            .map(|v| v as usize)
    };
    let text = |field: &str, default: &'static str| {
        extension.get(field).map_or(Some(default), |v| v.as_str())
    };
    let buffer = number("buffer").ok_or("has no buffer")?;
    let offset = number("byteOffset").unwrap_or(0);
    let length = number("byteLength").ok_or("has no byteLength")?;
    let stride = number("byteStride").ok_or("has no byteStride")?;
    let count = number("count").ok_or("has no count")?;
    let mode = text("mode", "").ok_or("has a mode that is not a string")?;
    let filter = text("filter", "NONE").ok_or("has a filter that is not a string")?;
    let source = buffers
        .get(buffer)
        .and_then(|b| b.get(offset..offset.checked_add(length)?))
        .ok_or_else(|| {
            format!(
                "its compressed bytes {offset}..{} lie outside buffer {buffer}",
                offset.saturating_add(length)
            )
        })?;
    // The extension requires the view's byteLength to be exactly what the stream decodes to.
    let size = count
        .checked_mul(stride)
        .filter(|&s| s == view_length)
        .ok_or_else(|| {
            format!("{count} elements of {stride} bytes are not the view's {view_length} bytes")
        })?;
    // Decoded into 4-byte words: the filters read the data as 16- and 32-bit integers.
    let mut words = vec![0u32; size.div_ceil(4)];
    let target = words.as_mut_ptr().cast::<std::ffi::c_void>();
    let status = match mode {
        "ATTRIBUTES" => {
            if stride == 0 || stride > 256 || !stride.is_multiple_of(4) {
                return Err(format!(
                    "byteStride {stride} of an ATTRIBUTES stream is not a multiple of 4 in 4..256"
                ));
            }
            // SAFETY: `target` holds at least `count * stride` bytes and `source` is a valid
            // slice; the decoder reads only `source` and writes only `target`.
            unsafe {
                meshopt::ffi::meshopt_decodeVertexBuffer(
                    target,
                    count,
                    stride,
                    source.as_ptr(),
                    source.len(),
                )
            }
        }
        "TRIANGLES" | "INDICES" => {
            if stride != 2 && stride != 4 {
                return Err(format!(
                    "byteStride {stride} of an index stream is not 2 or 4"
                ));
            }
            if mode == "TRIANGLES" && !count.is_multiple_of(3) {
                return Err(format!(
                    "a TRIANGLES stream has {count} indices, not a multiple of 3"
                ));
            }
            // SAFETY: as above, `target` holds `count * stride` bytes.
            unsafe {
                if mode == "TRIANGLES" {
                    meshopt::ffi::meshopt_decodeIndexBuffer(
                        target,
                        count,
                        stride,
                        source.as_ptr(),
                        source.len(),
                    )
                } else {
                    meshopt::ffi::meshopt_decodeIndexSequence(
                        target,
                        count,
                        stride,
                        source.as_ptr(),
                        source.len(),
                    )
                }
            }
        }
        other => {
            return Err(format!(
                "has mode '{other}', not ATTRIBUTES, TRIANGLES or INDICES"
            ))
        }
    };
    if status != 0 {
        return Err(format!(
            "the meshopt decoder rejects the compressed stream (status {status})"
        ));
    }
    apply_filter(filter, mode, &mut words, count, stride)?;
    Ok(words
        .iter()
        .flat_map(|w| w.to_ne_bytes())
        .take(size)
        .collect())
}

/// Undoes the encoder's filter in place (the extension's "Filters" section).
fn apply_filter(
    filter: &str,
    mode: &str,
    data: &mut [u32],
    count: usize,
    stride: usize,
) -> Result<(), String> {
    if filter != "NONE" && mode != "ATTRIBUTES" {
        return Err(format!(
            "filter {filter} on a {mode} stream; filters apply to ATTRIBUTES only"
        ));
    }
    let allowed = match filter {
        "NONE" => return Ok(()),
        "OCTAHEDRAL" | "COLOR" => stride == 4 || stride == 8,
        "QUATERNION" => stride == 8,
        "EXPONENTIAL" => stride.is_multiple_of(4),
        other => return Err(format!("has the unknown filter '{other}'")),
    };
    if !allowed {
        return Err(format!(
            "filter {filter} does not allow byteStride {stride}"
        ));
    }
    let pointer = data.as_mut_ptr().cast();
    // SAFETY: `data` holds at least `count * stride` bytes and the stride is one the filter accepts.
    unsafe {
        match filter {
            "OCTAHEDRAL" => meshopt::ffi::meshopt_decodeFilterOct(pointer, count, stride),
            "QUATERNION" => meshopt::ffi::meshopt_decodeFilterQuat(pointer, count, stride),
            "EXPONENTIAL" => meshopt::ffi::meshopt_decodeFilterExp(pointer, count, stride),
            _ => meshopt::ffi::meshopt_decodeFilterColor(pointer, count, stride),
        }
    }
    Ok(())
}
