//! Links with the BSP's memory layout (imxrt-rt's `t4link.x`, the Teensy 4.1's 8 MB flash and
//! 1 MB RAM in its ITCM, DTCM and OCRAM banks).
fn main() {
    println!("cargo:rustc-link-arg-bins=-Tt4link.x");
}
