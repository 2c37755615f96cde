//! Embeds libtorch's folder (exported by torch-sys as DEP_TCH_LIBTORCH_LIB) as an
//! rpath, so binaries and tests run without LD_LIBRARY_PATH; and, when that libtorch
//! is a CUDA build, links `libtorch_cuda` for real. torch-sys asks for it, but the
//! linker's `--as-needed` drops it (nothing refers to its symbols directly: its
//! kernels register themselves when it loads), and then `tch::Cuda::is_available()`
//! is false on a GPU machine. Against a CPU-only libtorch nothing changes.
fn main() {
    println!("cargo:rerun-if-env-changed=DEP_TCH_LIBTORCH_LIB");
    if let Ok(dir) = std::env::var("DEP_TCH_LIBTORCH_LIB") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
        let cuda = std::path::Path::new(&dir).join("libtorch_cuda.so");
        println!("cargo:rerun-if-changed={}", cuda.display());
        if cuda.is_file() {
            println!("cargo:rustc-link-arg=-Wl,--no-as-needed,-ltorch_cuda,--as-needed");
        }
    }
}
