//! The `prtracer` command line: a thin layer over the library.

#[macro_use]
extern crate prtracer;

#[macro_use]
mod cli;

use clap::Parser;
use cli::{Cli, Command};

/// Makes every large allocation a mapping of its own, returned to the system when freed.
///
/// glibc's malloc raises its mmap threshold each time a mapped block is freed (up to 32 MiB,
/// mallopt(3) `M_MMAP_THRESHOLD`), and then serves large blocks from its heaps, where freed
/// memory stays resident: the load's and the build's temporaries, freed before the next stage,
/// then still counted in the render's peak memory (BENCHMARKS.md, "Memory per triangle"). Setting
/// the threshold to its initial 128 KiB turns the adjustment off. Only for the commands that
/// render once: `bench` times repeated builds, which reuse resident memory faster than fresh.
fn release_freed_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes the allocator's policy for later allocations.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 128 * 1024);
    }
}

fn main() {
    let cli = Cli::parse();
    if matches!(cli.command, None | Some(Command::Render(_))) {
        release_freed_memory();
    }
    let result = match &cli.command {
        None => cli::render::run(&cli::RenderArgs::default()),
        Some(Command::Render(args)) => cli::render::run(args),
        Some(Command::Info(args)) => cli::info::run(args),
        Some(Command::Gallery(args)) => cli::gallery::run(args),
        Some(Command::Converge(args)) => cli::converge::run(args),
        Some(Command::Stress(args)) => cli::stress::run(args),
        Some(Command::Bench(args)) => cli::bench::run(args),
        Some(Command::Assemble(args)) => cli::assemble::run(args),
        Some(Command::Tiles(args)) => cli::assemble::print_tiles(args),
    };
    if let Err(e) = result {
        diag!("error: {e:#}");
        std::process::exit(1);
    }
}
