//! Parses the decoding bench's OBJ frame (2.39 MB, 65,024 triangles) from
//! memory a number of times and prints the best and the mean MB/s.
//!
//! The best of many runs is what a change to the parser moves; the mean is
//! what a busy machine gives. With a small count it is also the program to
//! run under `valgrind --tool=cachegrind` for instructions per line.
//!
//! ```text
//! cargo run --release -p voltrack-io --example parse_obj_frame -- 300 [THREADS]
//! ```

#[path = "../tests/support/sphere.rs"]
mod sphere;

use std::path::Path;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let count = number(args.next(), "the parse count", 300);
    let threads = number(args.next(), "the thread count", 1);
    let text = voltrack_io::obj::obj_string(
        &sphere::sphere_positions(0, sphere::SLICES),
        &sphere::sphere_triangles(sphere::SLICES),
    );
    let bytes = text.as_bytes();
    let (mut best, mut total) = (f64::INFINITY, 0.0);
    for _ in 0..count {
        let start = Instant::now();
        let mesh = voltrack_io::obj::parse_obj_threads(
            std::hint::black_box(bytes),
            Path::new("frame.obj"),
            threads,
        )
        .expect("the bench frame parses");
        let seconds = start.elapsed().as_secs_f64();
        std::hint::black_box(mesh);
        best = best.min(seconds);
        total += seconds;
    }
    let mb = bytes.len() as f64 / 1e6;
    println!(
        "{mb:.2} MB, {count} parses on {threads} thread(s): best {:.1} MB/s, mean {:.1} MB/s",
        mb / best,
        mb * count as f64 / total
    );
}

fn number(arg: Option<String>, what: &str, default: usize) -> usize {
    arg.map_or(default, |a| {
        a.parse().ok().filter(|&n| n > 0).unwrap_or_else(|| {
            eprintln!("{what} must be a positive number, not {a:?}");
            std::process::exit(2)
        })
    })
}
