//! Debian's static libjpeg (linked by tmqa-distort so that nothing needs libjpeg at run time)
//! is not position-independent code, which a shared library such as this extension module
//! must be. `-z notext` lets the loader patch its absolute addresses (text relocations); its
//! one reference to a libc variable, `stderr`, is bound to this module's own (src/jpeg.rs),
//! which `-Bsymbolic` makes final (references inside the module go to its own definitions).

fn main() {
    println!("cargo:rustc-cdylib-link-arg=-Wl,-z,notext");
    println!("cargo:rustc-cdylib-link-arg=-Wl,-Bsymbolic");
}
