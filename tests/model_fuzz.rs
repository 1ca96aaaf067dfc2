//! Mutated model sources never panic the parser or the interpreter: they
//! derive a model or return a diagnostic.

use proptest::prelude::*;

const SEED: &str = include_str!("../examples/models/sphere_muscle.rs");
const PENDULUM: &str = include_str!("../examples/models/double_pendulum.rs");

const TOKENS: &[&str] = &[
    "(",
    ")",
    "[",
    "]",
    "{",
    "}",
    ";",
    ",",
    ".",
    "+",
    "-",
    "*",
    "/",
    "=",
    "let ",
    "0",
    "1.5",
    "-0.0",
    "1e308",
    "N",
    "N.x",
    "O",
    "theta",
    "R",
    "sin(",
    "powi(",
    "normalize()",
    "magnitude()",
    "Point::new()",
    "coordinate(",
    "parameter(",
    "\"XYZ\"",
    "/ 0",
    "sqrt(-1)",
    "acos(2)",
    "for",
    "|x|",
    "?",
    "&",
    "!",
    "::",
    "fn f() {}",
    "'a",
    "0x1",
    "1u8",
];

fn mutate(src: &str, ops: &[(u8, usize, usize)]) -> String {
    let mut s: Vec<char> = src.chars().collect();
    for &(kind, a, b) in ops {
        if s.is_empty() {
            break;
        }
        let i = a % s.len();
        match kind % 3 {
            0 => {
                let j = (i + b % 12).min(s.len());
                s.drain(i..j);
            }
            1 => {
                let t = TOKENS[b % TOKENS.len()];
                for (k, c) in t.chars().enumerate() {
                    s.insert(i + k, c);
                }
            }
            _ => {
                let j = b % s.len();
                s.swap(i, j);
            }
        }
    }
    s.into_iter().collect()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]

    #[test]
    fn mutated_seed_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        let src = mutate(SEED, &ops);
        // The library's own entry point, on this thread, so a panic fails the test.
        let _ = sinew_codegen::lang::parse_model(&src, "fuzz.rs");
    }

    #[test]
    fn mutated_pendulum_never_panics(ops in prop::collection::vec((any::<u8>(), any::<usize>(), any::<usize>()), 1..6)) {
        let src = mutate(PENDULUM, &ops);
        let _ = sinew_codegen::lang::parse_model(&src, "fuzz.rs");
    }

    #[test]
    fn arbitrary_text_never_panics(s in "\\PC{0,200}") {
        let _ = sinew_codegen::lang::parse_model(&s, "fuzz.rs");
        let wrapped = format!("fn m() {{ let q = coordinate(0.0, 0.0); {s} }}");
        let _ = sinew_codegen::lang::parse_model(&wrapped, "fuzz.rs");
    }
}
