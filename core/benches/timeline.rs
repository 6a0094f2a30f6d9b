//! Timeline reduction benchmark: 600,000 samples × 3 axes (10 minutes of 1 kHz
//! IMU) to 2,000 pixel columns, directly and through the min/max pyramid; and
//! derived series over them (a norm, an integral against a 60 Hz series).
//! Run with `cargo bench -p gyrolens-core --bench timeline`.

use gyrolens_core::derived::{Sampled, derive};
use gyrolens_core::timeline::{Pyramid, reduce_min_max};

// Shared bench helpers; not every bench uses all of them.
#[allow(dead_code)]
mod common;

fn main() {
    const N: usize = 600_000;
    let t: Vec<f64> = (0..N).map(|i| i as f64 * 1000.0).collect();
    let axes: Vec<Vec<f32>> = (0..3)
        .map(|a| {
            (0..N)
                .map(|i| ((i as f32) * 0.0007 + a as f32).sin() * 20.0)
                .collect()
        })
        .collect();
    let (t0, t1) = (t[0], t[N - 1]);
    let (direct, direct_min) = common::time(21, || {
        axes.iter()
            .map(|v| reduce_min_max(&t, v, t0, t1, 2000).len())
            .sum::<usize>()
    });
    let (build, _) = common::time(5, || {
        axes.iter()
            .map(|v| Pyramid::build(&t, v))
            .collect::<Vec<_>>()
    });
    let pyramids: Vec<Pyramid> = axes.iter().map(|v| Pyramid::build(&t, v)).collect();
    let (full, full_min) = common::time(101, || {
        pyramids
            .iter()
            .map(|p| p.reduce(t0, t1, 2000).map_or(0, |c| c.len()))
            .sum::<usize>()
    });
    let (half, _) = common::time(101, || {
        pyramids
            .iter()
            .map(|p| {
                p.reduce(t0, t0 + (t1 - t0) / 2.0, 2000)
                    .map_or(0, |c| c.len())
            })
            .sum::<usize>()
    });
    println!("min/max reduction of {N} samples × 3 axes to 2000 columns:");
    println!(
        "  direct: median {:.3} ms (min {:.3} ms)",
        direct * 1e3,
        direct_min * 1e3
    );
    println!(
        "  pyramid: build {:.1} ms once; whole range median {:.3} ms (min {:.3} ms); half range {:.3} ms",
        build * 1e3,
        full * 1e3,
        full_min * 1e3,
        half * 1e3
    );
    // Derived series: the axes as gyro_x/y/z, and a 60 Hz euler_roll.
    let names = ["gyro_x", "gyro_y", "gyro_z"];
    let roll_t: Vec<f64> = (0..36_000).map(|i| f64::from(i) * 1e6 / 60.0).collect();
    let roll: Vec<f32> = roll_t.iter().map(|t| (t * 1e-6).sin() as f32).collect();
    let lookup = |name: &str| {
        if name == "euler_roll" {
            return Some(Sampled {
                time_us: roll_t.clone(),
                values: roll.clone(),
            });
        }
        let i = names.iter().position(|n| *n == name)?;
        Some(Sampled {
            time_us: t.clone(),
            values: axes[i].clone(),
        })
    };
    let known: Vec<String> = names.iter().map(|n| (*n).to_owned()).collect();
    let (norm, _) = common::time(5, || {
        derive("norm(gyro)", &lookup, &known)
            .map(|d| d.values.len())
            .unwrap_or(0)
    });
    let (difference, _) = common::time(5, || {
        derive("gyro_x_integral - euler_roll", &lookup, &known)
            .map(|d| d.values.len())
            .unwrap_or(0)
    });
    println!("derived series over {N} samples:");
    println!(
        "  norm(gyro): median {:.1} ms; gyro_x_integral - euler_roll (interpolated): median {:.1} ms",
        norm * 1e3,
        difference * 1e3
    );
}
