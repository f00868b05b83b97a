//! Reading a large input file by mapping it: `read(2)` of a 100 MB scan copies it out of the
//! page cache into fresh, zeroed memory (about 120 ms of one core, more with two loads at
//! once), where a populated read-only mapping of the cached pages takes about 25 ms.
//!
//! A mapping has one hazard a copy has not: if another program truncates the file while it is
//! mapped, touching the lost pages raises `SIGBUS`. So mapping is something a process opts into
//! ([`map_large_files`], which the `tmqa` executable calls at its start): it installs a handler
//! that, for an address in one of the mappings made here, prints the file's name and what
//! happened and exits with [`TRUNCATED_EXIT_CODE`] (bad input: the file changed under the
//! reader), and passes any other `SIGBUS` on to the handler it replaced. A library caller (the
//! Python extension) never opts in, so its process is never ended by a signal it did not ask
//! for: it reads.

use std::fs::File;
use std::io;
use std::ops::Deref;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicUsize, Ordering};
use std::sync::OnceLock;

/// Files of this size or more are mapped once [`map_large_files`] was called; smaller ones
/// are read, as before (the size from which the OBJ reader already read a file in two halves
/// on two threads).
pub const MAP_FROM_BYTES: u64 = 8 << 20;

/// The exit code of a process whose mapped input was truncated under it: 3, bad input data
/// (docs/bad-input.md).
pub const TRUNCATED_EXIT_CODE: i32 = 3;

/// A read-only, populated mapping of a whole file, registered with the `SIGBUS` handler for
/// as long as it lives.
pub struct Mapping {
    map: memmap2::Mmap,
    slot: &'static Slot,
}

impl Deref for Mapping {
    type Target = [u8];

    fn deref(&self) -> &[u8] {
        &self.map
    }
}

impl Drop for Mapping {
    fn drop(&mut self) {
        // Every thread that read the mapping has finished with it (it is borrowed while they
        // run), so no fault in it can be in flight: the slot can go before the pages do.
        self.slot.release();
    }
}

/// The file mapped, when it is large and this process called [`map_large_files`]; `None`
/// when the caller should read it instead (a small file, a process that did not opt in, every
/// slot taken, a file system that cannot map).
pub fn map(path: &Path) -> io::Result<Option<Mapping>> {
    if !MAPPING_ENABLED.load(Ordering::Acquire) {
        return Ok(None);
    }
    let file = File::open(path)?;
    if file.metadata()?.len() < MAP_FROM_BYTES {
        return Ok(None);
    }
    let Some(slot) = Slot::claim(path) else {
        return Ok(None);
    };
    // SAFETY: the mapping is read-only; the one way another program can invalidate it,
    // truncating the file, raises SIGBUS, which the handler installed by `map_large_files`
    // turns into an error exit naming the file (the slot holds its address range from before
    // the first access).
    match unsafe { memmap2::MmapOptions::new().populate().map(&file) } {
        Ok(map) => {
            slot.register(&map);
            Ok(Some(Mapping { map, slot }))
        }
        Err(_) => {
            slot.release();
            Ok(None)
        }
    }
}

static MAPPING_ENABLED: AtomicBool = AtomicBool::new(false);

/// Lets [`map`] map large files in this process, installing the `SIGBUS` handler first;
/// without a handler (the call fails) files keep being read.
pub fn map_large_files() {
    #[cfg(target_os = "linux")]
    {
        static INSTALLED: OnceLock<bool> = OnceLock::new();
        if *INSTALLED.get_or_init(install_handler) {
            MAPPING_ENABLED.store(true, Ordering::Release);
        }
    }
}

/// One mapping's address range and file name, readable from a signal handler: plain atomics,
/// the name in a leaked buffer that lives until the slot is released.
struct Slot {
    claimed: AtomicBool,
    start: AtomicUsize,
    end: AtomicUsize,
    name: AtomicPtr<u8>,
    name_len: AtomicUsize,
}

/// At most this many mappings at once (a pair's two meshes, a few workers'); past it, files
/// are read.
const SLOTS: usize = 16;

static SLOT_TABLE: [Slot; SLOTS] = [const {
    Slot {
        claimed: AtomicBool::new(false),
        start: AtomicUsize::new(0),
        end: AtomicUsize::new(0),
        name: AtomicPtr::new(std::ptr::null_mut()),
        name_len: AtomicUsize::new(0),
    }
}; SLOTS];

impl Slot {
    fn claim(path: &Path) -> Option<&'static Slot> {
        let slot = SLOT_TABLE.iter().find(|slot| {
            slot.claimed
                .compare_exchange(false, true, Ordering::AcqRel, Ordering::Relaxed)
                .is_ok()
        })?;
        let name: Box<[u8]> = path.as_os_str().as_encoded_bytes().into();
        slot.name_len.store(name.len(), Ordering::Relaxed);
        slot.name
            .store(Box::into_raw(name).cast(), Ordering::Release);
        Some(slot)
    }

    fn register(&self, map: &memmap2::Mmap) {
        let start = map.as_ptr() as usize;
        self.end.store(start + map.len(), Ordering::Release);
        self.start.store(start, Ordering::Release);
    }

    fn release(&self) {
        self.start.store(0, Ordering::Release);
        self.end.store(0, Ordering::Release);
        let name = self.name.swap(std::ptr::null_mut(), Ordering::AcqRel);
        if !name.is_null() {
            let len = self.name_len.load(Ordering::Relaxed);
            // SAFETY: `name` came from `Box::into_raw` of a `[u8]` of `len` bytes in `claim`,
            // and the swap above took it out of the slot, so it is freed once.
            drop(unsafe { Box::from_raw(std::ptr::slice_from_raw_parts_mut(name, len)) });
        }
        self.claimed.store(false, Ordering::Release);
    }

    /// The file name of the mapping holding `address`, if one does.
    fn holding(address: usize) -> Option<&'static [u8]> {
        SLOT_TABLE.iter().find_map(|slot| {
            let start = slot.start.load(Ordering::Acquire);
            (start != 0 && address >= start && address < slot.end.load(Ordering::Acquire)).then(
                || {
                    let name = slot.name.load(Ordering::Acquire);
                    // SAFETY: a slot with a start holds its name until it is released, which
                    // its owner does only after every access to the mapping.
                    unsafe {
                        std::slice::from_raw_parts(name, slot.name_len.load(Ordering::Relaxed))
                    }
                },
            )
        })
    }
}

#[cfg(target_os = "linux")]
struct Previous(libc::sigaction);

// SAFETY: the saved disposition is plain data, written once before the handler is installed.
#[cfg(target_os = "linux")]
unsafe impl Sync for Previous {}
#[cfg(target_os = "linux")]
unsafe impl Send for Previous {}

#[cfg(target_os = "linux")]
static PREVIOUS: OnceLock<Previous> = OnceLock::new();

#[cfg(target_os = "linux")]
fn install_handler() -> bool {
    // SAFETY: sigaction with a zeroed, then filled, struct; the handler only reads atomics,
    // writes to stderr and exits, or restores the previous disposition (all async-signal-safe).
    unsafe {
        let mut previous: libc::sigaction = std::mem::zeroed();
        if libc::sigaction(libc::SIGBUS, std::ptr::null(), &mut previous) != 0 {
            return false;
        }
        let _ = PREVIOUS.set(Previous(previous));
        let mut action: libc::sigaction = std::mem::zeroed();
        let handler: extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void) =
            on_sigbus;
        action.sa_sigaction = handler as usize;
        action.sa_flags = libc::SA_SIGINFO | libc::SA_ONSTACK;
        libc::sigemptyset(&mut action.sa_mask);
        libc::sigaction(libc::SIGBUS, &action, std::ptr::null_mut()) == 0
    }
}

#[cfg(target_os = "linux")]
extern "C" fn on_sigbus(signal: libc::c_int, info: *mut libc::siginfo_t, _: *mut libc::c_void) {
    // SAFETY: the kernel passes a valid siginfo to an SA_SIGINFO handler.
    let address = unsafe { (*info).si_addr() } as usize;
    if let Some(name) = Slot::holding(address) {
        for part in [
            &b"error: "[..],
            name,
            b": the file was truncated while tmqa read it (another program changed it)\n",
        ] {
            // SAFETY: write(2) of a valid buffer; a short or failed write loses only the message.
            unsafe { libc::write(2, part.as_ptr().cast(), part.len()) };
        }
        // SAFETY: _exit is async-signal-safe; nothing half-written is left, since every output
        // is written through a temporary that the next run removes.
        unsafe { libc::_exit(TRUNCATED_EXIT_CODE) };
    }
    // Not a mapping of ours: the previous disposition (the default, or std's stack-overflow
    // guard) comes back and the faulting access, run again on return, meets it.
    if let Some(previous) = PREVIOUS.get() {
        // SAFETY: restores the disposition saved at installation.
        unsafe { libc::sigaction(signal, &previous.0, std::ptr::null_mut()) };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_large_file_is_mapped_and_holds_its_bytes() {
        map_large_files();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("large.obj");
        let bytes: Vec<u8> = (0..MAP_FROM_BYTES + 12_345)
            .map(|i| (i % 251) as u8)
            .collect();
        std::fs::write(&path, &bytes).unwrap();
        let contents = map(&path).unwrap().expect("a large file is mapped");
        assert!(*contents == bytes[..]);
        let name = path.as_os_str().as_encoded_bytes();
        let start = contents.as_ptr() as usize;
        assert_eq!(Slot::holding(start + 77), Some(name));
        assert_eq!(Slot::holding(start + bytes.len()), None);
        drop(contents);
        assert_eq!(Slot::holding(start + 77), None);
        // A small file is left to be read.
        std::fs::write(&path, b"v 0 0 0\n").unwrap();
        assert!(map(&path).unwrap().is_none());
    }

    /// The child of the test below: maps a large file, truncates it and touches a lost page.
    const TRUNCATING_CHILD: &str = "TMQA_IO_TRUNCATING_CHILD";

    #[test]
    fn a_mapped_file_truncated_under_the_reader_ends_it_with_an_error_naming_the_file() {
        if let Some(path) = std::env::var_os(TRUNCATING_CHILD) {
            map_large_files();
            let contents = map(Path::new(&path))
                .unwrap()
                .expect("a large file is mapped");
            std::fs::OpenOptions::new()
                .write(true)
                .open(&path)
                .unwrap()
                .set_len(0)
                .unwrap();
            let sum: u64 = contents.iter().step_by(4096).map(|&b| u64::from(b)).sum();
            panic!("the lost pages were read ({sum}) instead of raising SIGBUS");
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("truncated.obj");
        std::fs::write(&path, vec![b'#'; MAP_FROM_BYTES as usize * 2]).unwrap();
        let out = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "mapped::tests::a_mapped_file_truncated_under_the_reader_ends_it_with_an_error_naming_the_file",
                "--test-threads=1",
            ])
            .env(TRUNCATING_CHILD, &path)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(TRUNCATED_EXIT_CODE), "{stderr}");
        assert!(
            stderr.contains(&format!(
                "error: {}: the file was truncated while tmqa read it",
                path.display()
            )),
            "{stderr}"
        );
    }
}
