//! The FMU's binary finds the `libmujoco.so.3.17.0` shipped beside it in
//! `binaries/linux64/` through an `$ORIGIN` rpath (FMI 2.0 §2.4 allows extra files
//! there), so the importer needs no `LD_LIBRARY_PATH`.

fn main() {
    println!("cargo::rustc-link-arg-cdylib=-Wl,-rpath,$ORIGIN");
}
