//! Derivation time: the seed model from source to M and f, and the planar
//! and 3-D N-link chains for N up to 20 (prints node and rhs operation
//! counts for the README's table).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};

const SEED: &str = include_str!("../../examples/models/sphere_muscle.rs");

fn seed(c: &mut Criterion) {
    c.bench_function("derive/sphere_muscle", |b| {
        b.iter(|| {
            sinew_codegen::lang::parse_model(std::hint::black_box(SEED), "sphere_muscle.rs")
                .unwrap()
        })
    });
}

/// (name, source for N links, the Ns, whether by Lagrange's method).
type Family = (&'static str, fn(usize) -> String, &'static [usize], bool);

fn chain(c: &mut Criterion) {
    use sinew_codegen::optimize::{Kind, Program};
    let lagrange =
        |src: String| src.replacen("() {\n", "() {\n    formulation(\"lagrange\");\n", 1);
    let families: [Family; 4] = [
        (
            "n_link_chain",
            sinew_codegen::samples::n_link_chain,
            &[1, 2, 4, 8, 12, 16, 20],
            false,
        ),
        (
            "spatial_chain",
            sinew_codegen::samples::spatial_chain,
            &[1, 2, 4, 8, 12, 16, 20],
            false,
        ),
        // The same chains by Lagrange's method, for the README's comparison.
        (
            "n_link_chain_lagrange",
            sinew_codegen::samples::n_link_chain,
            &[4, 8, 12, 20],
            true,
        ),
        (
            "spatial_chain_lagrange",
            sinew_codegen::samples::spatial_chain,
            &[4, 8, 12],
            true,
        ),
    ];
    for (family, make, sizes, by_lagrange) in families {
        let mut g = c.benchmark_group(format!("derive/{family}"));
        g.sample_size(10);
        for &n in sizes {
            let src = if by_lagrange {
                lagrange(make(n))
            } else {
                make(n)
            };
            let m = sinew_codegen::lang::parse_model(&src, "chain.rs").unwrap();
            let ops = Program::build(&m).function(Kind::Rhs).op_counts().total();
            eprintln!(
                "{family} N={n}: {} nodes, {} derivation, rhs {ops} operations",
                m.node_count(),
                m.formulation.name()
            );
            g.bench_with_input(BenchmarkId::from_parameter(n), &src, |b, src| {
                b.iter(|| sinew_codegen::lang::parse_model(src, "chain.rs").unwrap())
            });
        }
        g.finish();
    }
}

/// The whole optimizer, exact Jacobians and implicit form included, on the
/// chains (prints DAG nodes and the derivative functions' operations).
fn jacobians(c: &mut Criterion) {
    use sinew_codegen::optimize::{Derivatives, Kind, Program};
    for (family, make) in [
        (
            "n_link_chain",
            sinew_codegen::samples::n_link_chain as fn(usize) -> String,
        ),
        ("spatial_chain", sinew_codegen::samples::spatial_chain),
    ] {
        let mut g = c.benchmark_group(format!("program/{family}"));
        g.sample_size(10);
        for n in [2usize, 4, 8, 12] {
            let src = make(n);
            let m = sinew_codegen::lang::parse_model(&src, "chain.rs").unwrap();
            // Derivatives asked for: `Auto` leaves them out of long chains.
            let p = Program::build_with(&m, Derivatives::On);
            let ops = |k: Kind| p.function(k).op_counts().total();
            eprintln!(
                "{family} N={n}: {} model nodes, {} after the program; ops rhs {}, jacobian {}, residual_jacobian_x {}, residual_jacobian_xdot {}",
                m.node_count(),
                p.nodes,
                ops(Kind::Rhs),
                ops(Kind::Jacobian),
                ops(Kind::ResidualJacobianX),
                ops(Kind::ResidualJacobianXdot),
            );
            g.bench_with_input(BenchmarkId::from_parameter(n), &m, |b, m| {
                b.iter(|| Program::build_with(m, Derivatives::On))
            });
        }
        g.finish();
    }
}

/// Everything `sinew emit` does for the seed: parse, derive, optimize, and
/// render the Rust, the C header and source, and the manifest.
fn emit(c: &mut Criterion) {
    c.bench_function("emit/sphere_muscle (all files)", |b| {
        b.iter(|| {
            let m =
                sinew_codegen::lang::parse_model(std::hint::black_box(SEED), "sphere_muscle.rs")
                    .unwrap();
            let p = sinew_codegen::optimize::Program::build(&m);
            sinew_codegen::builder::render(&p, true, true, true)
        })
    });
}

/// What `#[sinew::model]` adds to a crate's build for the seed: the whole
/// expansion, from the function's tokens to the generated tokens.
fn expand(c: &mut Criterion) {
    let item: proc_macro2::TokenStream = SEED.parse().unwrap();
    c.bench_function("expand/sphere_muscle (attribute)", |b| {
        b.iter(|| {
            sinew_codegen::attribute::expand(
                proc_macro2::TokenStream::new(),
                std::hint::black_box(item.clone()),
            )
            .unwrap()
        })
    });
}

criterion_group!(benches, seed, chain, jacobians, emit, expand);
criterion_main!(benches);
