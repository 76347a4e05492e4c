//! Ray–triangle tests in ns per test: hit-heavy (every ray aimed at its triangle's centroid) and
//! miss-heavy (random rays past small triangles), each with the per-triangle data precomputed at
//! build time (`prepare_triangle` once, as the accelerators store it) and computed on the fly
//! from the three vertices (`prepare_triangle` inside the test): does the precomputation pay?
//! Per-ray data (`prepare_ray`) is computed outside the timed loop, as traversal amortises it.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3A;
use prtracer::{MollerTrumbore, PlaneBarycentric, Ray, TriangleIntersector, Watertight};
use std::hint::black_box;
use std::time::Duration;

const N: usize = 4096;

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 40) as f32 / 16_777_216.0 * 2.0 - 1.0
    }
    fn v(&mut self) -> Vec3A {
        Vec3A::new(self.f(), self.f(), self.f())
    }
}

/// (triangles, hit-heavy rays, miss-heavy rays), ray i paired with triangle i.
fn cases() -> (Vec<[Vec3A; 3]>, Vec<Ray>, Vec<Ray>) {
    let mut rng = Rng(42);
    let tris: Vec<[Vec3A; 3]> = (0..N)
        .map(|_| {
            let c = rng.v();
            [c + rng.v() * 0.1, c + rng.v() * 0.1, c + rng.v() * 0.1]
        })
        .collect();
    let hit = tris
        .iter()
        .map(|t| {
            let o = rng.v() * 4.0;
            Ray::new(o, (((t[0] + t[1]) + t[2]) / 3.0 - o).normalize())
        })
        .collect();
    let miss = (0..N).map(|_| Ray::new(rng.v() * 4.0, rng.v().normalize())).collect();
    (tris, hit, miss)
}

fn bench_one<I: TriangleIntersector>(c: &mut Criterion, tris: &[[Vec3A; 3]], sets: &[(&str, &[Ray])]) {
    let prepared: Vec<I::Triangle> = tris.iter().map(I::prepare_triangle).collect();
    let mut group = c.benchmark_group(format!("intersect/{}", I::NAME));
    group.sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    group.throughput(Throughput::Elements(N as u64));
    for &(kind, rays) in sets {
        let rd: Vec<I::RayData> = rays.iter().map(I::prepare_ray).collect();
        group.bench_function(BenchmarkId::new(kind, "precomputed"), |b| {
            b.iter(|| {
                let mut hits = 0u32;
                for ((t, r), d) in prepared.iter().zip(rays).zip(&rd) {
                    hits += I::intersect(black_box(t), r, d, f32::INFINITY).is_some() as u32;
                }
                hits
            })
        });
        group.bench_function(BenchmarkId::new(kind, "on-the-fly"), |b| {
            b.iter(|| {
                let mut hits = 0u32;
                for ((v, r), d) in tris.iter().zip(rays).zip(&rd) {
                    hits += I::intersect(&I::prepare_triangle(black_box(v)), r, d, f32::INFINITY).is_some() as u32;
                }
                hits
            })
        });
    }
    group.finish();
}

fn intersectors(c: &mut Criterion) {
    let (tris, hit, miss) = cases();
    let sets: [(&str, &[Ray]); 2] = [("hit-heavy", &hit), ("miss-heavy", &miss)];
    bench_one::<PlaneBarycentric>(c, &tris, &sets);
    bench_one::<MollerTrumbore>(c, &tris, &sets);
    bench_one::<Watertight>(c, &tris, &sets);
}

criterion_group!(benches, intersectors);
criterion_main!(benches);
