//! A video's length from its MP4 container: the movie header (`mvhd`) inside the `moov` box
//! (ISO/IEC 14496-12, section 8.2.2), read by seeking over the boxes, so thousands of videos
//! are checked at start in a moment and without ffprobe.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// The movie's duration in seconds.
pub fn duration_seconds(path: &Path) -> Result<f64, String> {
    let mut file = File::open(path).map_err(|e| e.to_string())?;
    let end = file.metadata().map_err(|e| e.to_string())?.len();
    let moov = find_box(&mut file, 0, end, b"moov")?.ok_or("not an MP4 file (no moov box)")?;
    let (start, stop) = moov;
    let (body, body_end) = find_box(&mut file, start, stop, b"mvhd")?.ok_or("no mvhd box")?;
    let mut header = [0u8; 32];
    let length = ((body_end - body) as usize).min(header.len());
    file.seek(SeekFrom::Start(body))
        .map_err(|e| e.to_string())?;
    file.read_exact(&mut header[..length])
        .map_err(|e| e.to_string())?;
    let be32 = |at: usize| u32::from_be_bytes(header[at..at + 4].try_into().unwrap());
    let be64 = |at: usize| u64::from_be_bytes(header[at..at + 8].try_into().unwrap());
    // Version 0: 32-bit creation and modification times, timescale, 32-bit duration;
    // version 1: 64-bit times and duration.
    let (timescale, duration) = match (header[0], length) {
        (0, 20..) => (be32(12), u64::from(be32(16))),
        (1, 32..) => (be32(20), be64(24)),
        _ => return Err("unreadable mvhd box".into()),
    };
    if timescale == 0 {
        return Err("mvhd timescale is 0".into());
    }
    Ok(duration as f64 / f64::from(timescale))
}

/// The body (start, end) of the first box of `kind` among the boxes in `start..end`.
fn find_box(
    file: &mut File,
    mut at: u64,
    end: u64,
    kind: &[u8; 4],
) -> Result<Option<(u64, u64)>, String> {
    while at + 8 <= end {
        let mut head = [0u8; 16];
        file.seek(SeekFrom::Start(at)).map_err(|e| e.to_string())?;
        file.read_exact(&mut head[..8]).map_err(|e| e.to_string())?;
        let mut size = u64::from(u32::from_be_bytes(head[..4].try_into().unwrap()));
        let mut header = 8;
        if size == 1 {
            file.read_exact(&mut head[8..]).map_err(|e| e.to_string())?;
            size = u64::from_be_bytes(head[8..].try_into().unwrap());
            header = 16;
        } else if size == 0 {
            size = end - at;
        }
        if size < header || at + size > end {
            return Err(format!("box at byte {at} overruns its container"));
        }
        if &head[4..8] == kind {
            return Ok(Some((at + header, at + size)));
        }
        at += size;
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn boxed(kind: &[u8; 4], body: &[u8]) -> Vec<u8> {
        let mut out = ((body.len() + 8) as u32).to_be_bytes().to_vec();
        out.extend_from_slice(kind);
        out.extend_from_slice(body);
        out
    }

    #[test]
    fn the_duration_is_the_movie_headers_after_skipping_other_boxes() {
        // ftyp, a large mdat before moov (as ffmpeg writes without faststart), then moov
        // holding another box and mvhd version 0 with timescale 1000 and duration 2500.
        let mut mvhd = vec![0u8; 4 + 8];
        mvhd.extend_from_slice(&1000u32.to_be_bytes());
        mvhd.extend_from_slice(&2500u32.to_be_bytes());
        mvhd.extend_from_slice(&[0u8; 80]);
        let moov = [boxed(b"trak", &[0u8; 20]), boxed(b"mvhd", &mvhd)].concat();
        let file = [
            boxed(b"ftyp", b"isom\0\0\x02\0"),
            boxed(b"mdat", &vec![7u8; 100_000]),
            boxed(b"moov", &moov),
        ]
        .concat();
        let path = std::env::temp_dir().join(format!("tmqa-mp4-test-{}.mp4", std::process::id()));
        std::fs::write(&path, &file).unwrap();
        assert_eq!(duration_seconds(&path), Ok(2.5));
        // Version 1: 64-bit times and duration, timescale 30000.
        let mut v1 = vec![1u8, 0, 0, 0];
        v1.extend_from_slice(&[0u8; 16]);
        v1.extend_from_slice(&30_000u32.to_be_bytes());
        v1.extend_from_slice(&240_000u64.to_be_bytes());
        std::fs::write(&path, boxed(b"moov", &boxed(b"mvhd", &v1))).unwrap();
        assert_eq!(duration_seconds(&path), Ok(8.0));
        // Truncated: a box claiming more bytes than the file has.
        std::fs::write(&path, &file[..5000]).unwrap();
        assert!(duration_seconds(&path).unwrap_err().contains("overruns"));
        std::fs::write(&path, b"not a video").unwrap();
        assert!(duration_seconds(&path).is_err());
        std::fs::remove_file(&path).unwrap();
    }
}
