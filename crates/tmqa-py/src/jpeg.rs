//! The `stderr` that the static libjpeg's message printer (`output_message` in jerror.c)
//! writes to. Its non-PIC code refers to `stderr` PC-relatively, which a shared library can
//! only satisfy with a definition of its own: this one, local to the module (the cdylib
//! exports only `PyInit__native`), opened on file descriptor 2 when the module loads.

/// Defined for libjpeg's objects; read only by C code.
#[no_mangle]
#[allow(non_upper_case_globals)]
static mut stderr: *mut libc::FILE = std::ptr::null_mut();

/// Points libjpeg's `stderr` at the process's standard error; called once, at import, before
/// any JPEG is decoded or encoded.
pub fn open_stderr() {
    // SAFETY: a plain store to a pointer only C reads, made before any thread of this module
    // can use libjpeg; fdopen's arguments are a valid descriptor and mode.
    unsafe {
        stderr = libc::fdopen(2, c"w".as_ptr());
    }
}
