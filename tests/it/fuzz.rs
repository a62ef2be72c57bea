//! The in-project fuzz harness: property-based (proptest, on stable), over the URDF loader,
//! the scenario resolver (and what `check` does after it) and the drive protocol decoder,
//! each seeded with every shipped file (or encoded packet) and mutated structure-aware.
//! The property of each target: no panic, every error on one line, and (for the decoder)
//! an accepted datagram re-encodes to a datagram that is accepted and re-encodes the same.
//!
//! Each target runs for `SVASIM_FUZZ_SECS` seconds (default 20, so about 60 s in all in
//! CI), in batches of proptest cases with seeds drawn from `SVASIM_FUZZ_SEED` (default
//! fixed, so CI is reproducible); a failure is shrunk by proptest and printed. To fuzz for
//! longer (docs/testing.md):
//!
//! ```text
//! SVASIM_FUZZ_SECS=600 SVASIM_FUZZ_SEED=$RANDOM cargo test --release -- fuzz --nocapture
//! ```

use crate::common::at;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Seconds each target runs for.
fn budget() -> Duration {
    let s = std::env::var("SVASIM_FUZZ_SECS")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(20.0);
    Duration::from_secs_f64(s.max(0.0))
}

/// The first seed of the batches.
fn first_seed() -> u64 {
    std::env::var("SVASIM_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(17)
}

/// Runs `strategy` against `test` in batches of 64 cases until the budget is spent; panics
/// (failing the test) with proptest's shrunk input on the first failure. Returns the number
/// of cases run.
fn fuzz<S: Strategy>(
    name: &str,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) -> u64
where
    S::Value: std::fmt::Debug,
{
    // The budget is time spent fuzzing, not waiting for the lock.
    let mut fuzzing = Duration::ZERO;
    let mut cases = 0u64;
    let mut seed = first_seed();
    while fuzzing < budget() || cases == 0 {
        let mut key = [0u8; 32];
        key[..8].copy_from_slice(&seed.to_le_bytes());
        key[8..8 + name.len().min(24)].copy_from_slice(&name.as_bytes()[..name.len().min(24)]);
        let mut runner = TestRunner::new_with_rng(
            Config {
                cases: 64,
                failure_persistence: None,
                ..Config::default()
            },
            TestRng::from_seed(RngAlgorithm::ChaCha, &key),
        );
        // A batch holds the real-time lock of the udp tests: their 1 kHz loops fail when
        // CPU-bound threads take both cores, and the three targets then share one core,
        // about 60 s in all beside the rest of the suite.
        let rt = crate::udp::REALTIME
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let batch = Instant::now();
        let result = runner.run(&strategy, &test);
        fuzzing += batch.elapsed();
        drop(rt);
        if let Err(e) = result {
            panic!("fuzz target {name}: seed {seed}: {e}");
        }
        cases += 64;
        seed += 1;
    }
    eprintln!(
        "fuzz target {name}: {cases} cases in {:.1} s, no failure",
        fuzzing.as_secs_f64()
    );
    cases
}

/// Every file under `dirs` (relative to the crate root) ending in `ext`, sorted.
fn seeds(dirs: &[&str], ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for d in dirs {
        let Ok(entries) = std::fs::read_dir(at(d)) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no seeds in {dirs:?}");
    out
}

/// Tokens that a mutation inserts: XML and TOML syntax, extreme numbers, long names.
const TOKENS: &[&str] = &[
    "<",
    ">",
    "/>",
    "\"",
    "'",
    "=",
    "[",
    "]",
    "{",
    "}",
    ",",
    "\n",
    "0",
    "-0",
    "1",
    "-1",
    "1e308",
    "-1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "NaN",
    "4294967296",
    "18446744073709551616",
    "9e18",
    "1e9",
    "1e-9",
    "1e-16",
    "<joint name=\"j\" type=\"revolute\">",
    "<link name=\"l\"/>",
    "<limit lower=\"1\" upper=\"-1\" effort=\"1\" velocity=\"1\"/>",
    "<origin xyz=\"nan 0 0\"/>",
    "<inertial><mass value=\"0\"/></inertial>",
    "[[sweep.axis]]\nkey = \"duration_s\"\nvalues = [1, 2]\n",
    "duration_s = 1e9\n",
    "[integration]\nmethod = \"adaptive\"\ntolerance_rad = 1e-16\n",
    "substeps = 4000000000\n",
    "\u{0}",
    "\u{feff}",
    "é",
];

/// One edit of a text: at a position given as a fraction of its length.
#[derive(Debug, Clone)]
enum Edit {
    /// Insert a token.
    Insert(f64, usize),
    /// Delete up to this many bytes.
    Delete(f64, usize),
    /// Repeat a stretch of up to this many bytes this many times.
    Repeat(f64, usize, usize),
    /// Replace the number at or after the position with a token.
    Number(f64, usize),
    /// Insert a name of this many characters.
    LongName(f64, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let at = 0.0..1.0f64;
    prop_oneof![
        (at.clone(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Insert(p, t)),
        (at.clone(), 1..64usize).prop_map(|(p, n)| Edit::Delete(p, n)),
        (at.clone(), 1..64usize, 1..8usize).prop_map(|(p, n, k)| Edit::Repeat(p, n, k)),
        (at.clone(), 0..TOKENS.len()).prop_map(|(p, t)| Edit::Number(p, t)),
        (
            at,
            prop_oneof![Just(300usize), Just(70_000usize), 1..2000usize]
        )
            .prop_map(|(p, n)| Edit::LongName(p, n)),
    ]
}

/// The byte offset at fraction `f` of `s`, moved back to a character boundary.
fn offset(s: &str, f: f64) -> usize {
    let mut i = ((s.len() as f64) * f) as usize;
    i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut s = text.to_string();
    for e in edits {
        match *e {
            Edit::Insert(p, t) => {
                let i = offset(&s, p);
                s.insert_str(i, TOKENS[t]);
            }
            Edit::Delete(p, n) => {
                let i = offset(&s, p);
                let j = offset(&s, ((i + n) as f64 / s.len().max(1) as f64).min(1.0));
                s.replace_range(i..j.max(i), "");
            }
            Edit::Repeat(p, n, k) => {
                let i = offset(&s, p);
                let j = offset(&s, ((i + n) as f64 / s.len().max(1) as f64).min(1.0));
                let piece = s[i..j.max(i)].repeat(k);
                s.insert_str(i, &piece);
            }
            Edit::Number(p, t) => {
                let i = offset(&s, p);
                if let Some(k) = s[i..].find(|c: char| c.is_ascii_digit()) {
                    let start = i + k;
                    let len = s[start..]
                        .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == '-'))
                        .unwrap_or(s.len() - start);
                    s.replace_range(start..start + len, TOKENS[t]);
                }
            }
            Edit::LongName(p, n) => {
                // Inside a quoted value most often: a name, a key, a path.
                let i = offset(&s, p);
                let at = s[i..].find('"').map_or(i, |k| i + k + 1);
                s.insert_str(at, &"n".repeat(n));
            }
        }
    }
    s
}

fn one_line(what: &str, msg: &str) -> Result<(), TestCaseError> {
    prop_assert!(
        !msg.contains('\n') && !msg.is_empty(),
        "{what}: the error is not one line: {msg:?}"
    );
    Ok(())
}

#[test]
fn fuzz_urdf_loader() {
    let files = seeds(
        &["robots", "tests/data/broken", "tests/data/corpus"],
        "urdf",
    );
    let texts: Vec<(PathBuf, String)> = files
        .iter()
        .map(|p| (p.clone(), std::fs::read_to_string(p).unwrap()))
        .collect();
    let strategy = (0..texts.len(), proptest::collection::vec(edit(), 0..6));
    fuzz("urdf", strategy, |(i, edits)| {
        let (path, text) = &texts[i];
        let mutated = apply(text, &edits);
        match svasim::model::parse_urdf_str(&mutated, path) {
            Ok(model) => {
                // What `check` prints of a valid model.
                let _ = model.joint_table();
            }
            Err(e) => one_line("urdf", &e.to_string())?,
        }
        Ok(())
    });
}

/// A value that a structure-aware mutation puts at a key.
fn toml_value() -> impl Strategy<Value = toml::Value> {
    use toml::Value;
    prop_oneof![
        prop_oneof![
            Just(0.0),
            Just(-1.0),
            Just(1e308),
            Just(1e-320),
            Just(f64::NAN),
            Just(f64::INFINITY),
            Just(1e9),
            Just(1e-9),
            Just(1e-16),
            -1e3..1e3f64
        ]
        .prop_map(Value::Float),
        prop_oneof![
            Just(0i64),
            Just(-1),
            Just(i64::MAX),
            Just(i64::MIN),
            Just(4_294_967_296),
            0..100i64
        ]
        .prop_map(Value::Integer),
        prop_oneof![
            Just(String::new()),
            Just("/dev/zero".to_string()),
            Just("../robots/arm4.urdf".to_string()),
            Just("n".repeat(300)),
            "[a-z_.]{1,12}"
        ]
        .prop_map(Value::String),
        any::<bool>().prop_map(Value::Boolean),
        Just(Value::Array(vec![])),
        Just(Value::Table(toml::Table::new())),
    ]
}

/// Every dotted path to a value in `t`.
fn key_paths(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let p = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if let toml::Value::Table(inner) = v {
            key_paths(inner, &p, out);
        }
        out.push(p);
    }
}

/// Sets (or removes, with `None`) the value at dotted `path` of `t`.
fn set_path(t: &mut toml::Table, path: &str, v: Option<toml::Value>) {
    let mut parts: Vec<&str> = path.split('.').collect();
    let last = parts.pop().unwrap();
    let mut cur = t;
    for p in parts {
        match cur.get_mut(p) {
            Some(toml::Value::Table(inner)) => cur = inner,
            _ => return,
        }
    }
    match v {
        Some(v) => {
            cur.insert(last.to_string(), v);
        }
        None => {
            cur.remove(last);
        }
    }
}

/// What happens to a scenario: text edits, then value edits at existing keys.
#[derive(Debug, Clone)]
struct ScenarioCase {
    seed: usize,
    text_edits: Vec<Edit>,
    /// (which key, by index modulo the keys; the new value, or removal).
    value_edits: Vec<(usize, Option<toml::Value>)>,
    /// A sweep of this many axes of two values over this key (index modulo the keys).
    sweep: Option<(usize, usize)>,
}

#[test]
fn fuzz_scenario_resolver() {
    let files = seeds(
        &[
            "scenarios",
            "tests/data",
            "tests/data/broken_scenarios",
            "tests/data/corpus",
        ],
        "toml",
    );
    let texts: Vec<(PathBuf, String)> = files
        .iter()
        .map(|p| (p.clone(), std::fs::read_to_string(p).unwrap()))
        .collect();
    let strategy = (
        0..texts.len(),
        proptest::collection::vec(edit(), 0..2),
        proptest::collection::vec(
            (
                any::<usize>(),
                proptest::option::weighted(0.8, toml_value()),
            ),
            0..5,
        ),
        proptest::option::weighted(0.1, (any::<usize>(), 1..70usize)),
    )
        .prop_map(|(seed, text_edits, value_edits, sweep)| ScenarioCase {
            seed,
            text_edits,
            value_edits,
            sweep,
        });
    fuzz("scenario", strategy, |case| {
        let (path, text) = &texts[case.seed];
        let mutated = apply(text, &case.text_edits);
        let Ok(mut table) = mutated.parse::<toml::Table>() else {
            return Ok(());
        };
        let mut keys = Vec::new();
        key_paths(&table, "", &mut keys);
        if !keys.is_empty() {
            for (k, v) in &case.value_edits {
                set_path(&mut table, &keys[k % keys.len()], v.clone());
            }
            if let Some((k, n)) = case.sweep {
                let key = &keys[k % keys.len()];
                let axes: Vec<toml::Value> = (0..n)
                    .map(|_| {
                        let mut a = toml::Table::new();
                        a.insert("key".into(), key.clone().into());
                        a.insert(
                            "values".into(),
                            toml::Value::Array(vec![1.into(), 2.into()]),
                        );
                        toml::Value::Table(a)
                    })
                    .collect();
                let mut sweep = toml::Table::new();
                sweep.insert("axis".into(), toml::Value::Array(axes));
                table.insert("sweep".into(), toml::Value::Table(sweep));
            }
        }
        check_table(path, table)
    });
}

/// What `svasim check` does with a scenario table: resolve it and, with a sweep of a few
/// points, every point; then the first steps of the run (the bounds let nothing huge in).
fn check_table(path: &Path, table: toml::Table) -> Result<(), TestCaseError> {
    match svasim::scenario::resolve_table(path, table) {
        Err(e) => one_line("scenario", &e.to_string()),
        Ok(scn) => {
            prop_assert!(scn.n_steps() as u64 <= svasim::scenario::bounds::MAX_STEPS);
            let mut short = scn.clone();
            short.duration_s = (scn.dt_s * 3.0).min(scn.duration_s);
            if let Err(e) = svasim::sim::runner::run(&short, svasim::sim::runner::Logging::Every(1))
            {
                one_line("run", &e.to_string())?;
            }
            Ok(())
        }
    }
}

/// A valid datagram of each kind, from a few numbers.
fn packet() -> impl Strategy<Value = Vec<u8>> {
    use svasim::hw::protocol::{encode, Header, Kind, Mode, Packet, StateJoint};
    (
        0u8..3,
        1usize..=16,
        any::<u32>(),
        any::<u64>(),
        any::<f32>(),
        any::<i32>(),
    )
        .prop_map(|(kind, n, seq, t_us, x, c)| {
            let header = |kind| Header {
                kind,
                n_joints: n as u8,
                flags: 1,
                seq,
                t_us,
            };
            let p = match kind {
                0 => Packet::Command {
                    header: header(Kind::Command),
                    modes: (0..n)
                        .map(|j| match j % 3 {
                            0 => Mode::Short,
                            1 => Mode::Voltage(x),
                            _ => Mode::Current(x),
                        })
                        .collect(),
                },
                1 => Packet::State {
                    header: header(Kind::State),
                    ack_seq: seq,
                    joints: (0..n)
                        .map(|_| StateJoint {
                            theta1_counts: c,
                            theta2_counts: -c,
                            counts_per_rev: 4096,
                            gage_nm: x,
                            current_a: x,
                            applied_vin_v: x,
                            flags: 7,
                        })
                        .collect(),
                },
                _ => Packet::Hello {
                    header: Header {
                        n_joints: 0,
                        ..header(Kind::Hello)
                    },
                },
            };
            encode(&p)
        })
}

#[test]
fn fuzz_protocol_decoder() {
    use svasim::hw::protocol::{crc32, decode, encode};
    let strategy = prop_oneof![
        // Arbitrary bytes.
        proptest::collection::vec(any::<u8>(), 0..600).prop_map(|b| (b, false)),
        // A valid datagram with bytes overwritten, the CRC made right again half the time
        // (so that the checks behind the CRC are reached).
        (
            packet(),
            proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
            any::<bool>(),
            -8i32..8
        )
            .prop_map(|(mut b, writes, fix_crc, resize)| {
                for (i, v) in writes {
                    let n = b.len();
                    b[i % n] = v;
                }
                let len = (b.len() as i32 + resize).max(0) as usize;
                b.resize(len, 0);
                if fix_crc && b.len() >= 4 {
                    let n = b.len();
                    let crc = crc32(&b[..n - 4]);
                    b[n - 4..].copy_from_slice(&crc.to_le_bytes());
                }
                (b, fix_crc)
            }),
    ];
    fuzz("protocol", strategy, |(bytes, _)| {
        if let Ok(p) = decode(&bytes) {
            // Reserved bytes are ignored on receipt (docs/driver-protocol.md: sent as 0), so
            // the property is on the re-encoding: accepted again, and stable.
            let again = encode(&p);
            let q = decode(&again);
            prop_assert!(q.is_ok(), "a re-encoded datagram is refused: {:?}", q);
            prop_assert_eq!(encode(&q.unwrap()), again, "re-encoding is stable");
        }
        Ok(())
    });
}
