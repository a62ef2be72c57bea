//! `svasim population` and `svasim merge`: the same table (byte for byte) serially, on two
//! workers and in four shards merged; the Latin hypercube's strata checked from the table;
//! the pass rates' Wilson intervals recomputed from the rows; bad input refused on one line.

use crate::common::{scenario_copy, scratch, svasim, write};
use std::path::Path;

/// spasm_elbow's population, shortened to 0.7 s a run (every sampled spasm onset, 0.2 to
/// 0.6 s, still falls inside it) and run with the scenario's own SVAs alone: 200 runs.
fn short_study(dir: &Path) -> std::path::PathBuf {
    scenario_copy(
        dir,
        "scenarios/spasm_elbow.toml",
        &[
            ("duration_s = 1.5", "duration_s = 0.7"),
            ("actuators = [\"sva\", \"stiff\", \"sea\"]\n", ""),
        ],
    )
}

fn column<'a>(header: &[&str], rows: &'a [Vec<&'a str>], name: &str) -> Vec<&'a str> {
    let c = header.iter().position(|h| *h == name).unwrap();
    rows.iter().map(|r| r[c]).collect()
}

#[test]
fn population_is_the_same_table_serially_on_two_workers_and_in_four_merged_shards() {
    let dir = scratch("population_same");
    let scn = short_study(&dir);
    let s = scn.to_str().unwrap();
    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let (ok, stdout, stderr) =
        svasim(&["population", s, "--workers", "1", "--out", &out("serial")]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("200 runs in"), "{stdout}");
    let (ok, _, stderr) = svasim(&["population", s, "--workers", "2", "--out", &out("two")]);
    assert!(ok, "{stderr}");
    let mut shards = Vec::new();
    for k in 1..=4 {
        let (ok, _, stderr) = svasim(&[
            "population",
            s,
            "--shard",
            &format!("{k}/4"),
            "--out",
            &out("shards"),
        ]);
        assert!(ok, "{stderr}");
        shards.push(out(&format!(
            "shards/spasm_elbow.population.shard-{k}-of-4.csv"
        )));
    }
    // Out of order on purpose: merge places rows by their run index.
    let merged = out("merged/spasm_elbow.population.csv");
    let mut args = vec!["merge", merged.as_str()];
    args.extend([&shards[2], &shards[0], &shards[3], &shards[1]].map(String::as_str));
    let (ok, stdout, stderr) = svasim(&args);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("merged 4 shards, 200 runs"), "{stdout}");

    let read = |p: &str| std::fs::read(dir.join(p)).unwrap();
    for file in [
        "spasm_elbow.population.csv",
        "spasm_elbow.population.parquet",
        "spasm_elbow.population.json",
    ] {
        let serial = read(&format!("serial/{file}"));
        assert_eq!(
            serial,
            read(&format!("two/{file}")),
            "{file}: 1 vs 2 workers"
        );
        assert_eq!(
            serial,
            read(&format!("merged/{file}")),
            "{file}: merged shards"
        );
    }

    // The table itself, checked from its text alone.
    let text = String::from_utf8(read("serial/spasm_elbow.population.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 200);
    let runs: Vec<usize> = column(&header, &rows, "run")
        .iter()
        .map(|r| r.parse().unwrap())
        .collect();
    assert_eq!(runs, (0..200).collect::<Vec<_>>());
    // Latin hypercube: each uniform parameter puts exactly one patient in each of the 200
    // equal strata of its range.
    for (key, low, high) in [
        ("patient.behaviours[0].onset_s", 0.2, 0.6),
        ("patient.behaviours[0].peak_nm", 2.0, 6.0),
    ] {
        let mut strata: Vec<usize> = column(&header, &rows, key)
            .iter()
            .map(|v| ((v.parse::<f64>().unwrap() - low) / (high - low) * 200.0).floor() as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..200).collect::<Vec<_>>(), "{key}");
    }
    // A choice of equal weights over 200 strata: exactly 200/k of each value.
    let count = |key: &str, v: &str| {
        column(&header, &rows, key)
            .iter()
            .filter(|x| **x == v)
            .count()
    };
    assert_eq!(count("patient.sex", "male"), 100);
    for mas in ["0.0", "1.0", "1.5", "2.0", "3.0"] {
        assert_eq!(count("patient.mas", mas), 40, "mas {mas}");
    }
    for m in column(&header, &rows, "patient.mass_kg") {
        let m: f64 = m.parse().unwrap();
        assert!((45.0..=120.0).contains(&m), "{m}");
    }
    parquet_holds_the_csv(
        &dir.join("serial/spasm_elbow.population.parquet"),
        &header,
        &rows,
    );
    // The summary's interval is Wilson's for the PASS rows counted here (the formula
    // written out again: centre and half-width of Wilson 1927).
    let passes = count("verdict", "PASS");
    let json: serde_json::Value =
        serde_json::from_slice(&read("serial/spasm_elbow.population.json")).unwrap();
    let cell = &json["cells"][0];
    assert_eq!(cell["cell"], "sva");
    assert_eq!(cell["passes"].as_u64().unwrap() as usize, passes);
    let (n, z) = (200.0, 1.959963984540054_f64);
    let p = passes as f64 / n;
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    let w = cell["wilson_95"].as_array().unwrap();
    assert!((w[0].as_f64().unwrap() - (centre - half).max(0.0)).abs() < 1e-12);
    assert!((w[1].as_f64().unwrap() - (centre + half).min(1.0)).abs() < 1e-12);
    assert!(json.get("shard").is_none());
    let shard: serde_json::Value =
        serde_json::from_slice(&read("shards/spasm_elbow.population.shard-2-of-4.json")).unwrap();
    assert_eq!(shard["shard"]["index"], 2);
    assert_eq!(shard["rows"], 50);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Parquet table read back with the parquet crate's record reader (not the writer's
/// code): the CSV's columns in order, every cell equal to the CSV's (numbers to the bit,
/// integers and booleans typed, an empty cell a null).
fn parquet_holds_the_csv(path: &Path, header: &[&str], rows: &[Vec<&str>]) {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    use parquet::record::Field;
    let reader = SerializedFileReader::new(std::fs::File::open(path).unwrap()).unwrap();
    let meta = reader.metadata().file_metadata();
    assert_eq!(meta.created_by(), Some("svasim"));
    assert_eq!(meta.num_rows() as usize, rows.len());
    let mut typed = [0usize; 4];
    for (r, row) in reader.get_row_iter(None).unwrap().enumerate() {
        let row = row.unwrap();
        let cells: Vec<(&String, &Field)> = row.get_column_iter().collect();
        assert_eq!(cells.len(), header.len());
        for (c, (name, field)) in cells.into_iter().enumerate() {
            assert_eq!(name, header[c]);
            let csv = rows[r][c];
            match field {
                Field::Null => assert_eq!(csv, "", "{name} row {r}"),
                Field::Long(v) => {
                    typed[0] += 1;
                    assert_eq!(v.to_string(), csv, "{name} row {r}");
                }
                Field::Double(v) => {
                    typed[1] += 1;
                    assert_eq!(v.to_bits(), csv.parse::<f64>().unwrap().to_bits(), "{name}");
                }
                Field::Bool(v) => {
                    typed[2] += 1;
                    assert_eq!(v.to_string(), csv, "{name} row {r}");
                }
                Field::Str(v) => {
                    typed[3] += 1;
                    assert_eq!(v, csv, "{name} row {r}");
                }
                other => panic!("{name}: unexpected {other:?}"),
            }
        }
    }
    // run and patient as integers, complete and task_achieved as booleans, the verdict and
    // the sex and actuator as text, the measured columns as numbers.
    assert!(typed.iter().all(|&n| n >= 2 * rows.len()), "{typed:?}");
}

#[test]
fn merge_refuses_missing_repeated_and_unfinished_shards() {
    let dir = scratch("population_merge");
    let scn = scenario_copy(
        &dir,
        "scenarios/spasm_elbow.toml",
        &[
            ("duration_s = 1.5", "duration_s = 0.05"),
            ("size = 200", "size = 6"),
        ],
    );
    let s = scn.to_str().unwrap();
    let o = dir.join("o");
    let shard = |k: usize| {
        o.join(format!("spasm_elbow.population.shard-{k}-of-3.csv"))
            .to_str()
            .unwrap()
            .to_string()
    };
    for k in 1..=3 {
        let (ok, _, e) = svasim(&[
            "population",
            s,
            "--shard",
            &format!("{k}/3"),
            "--out",
            o.to_str().unwrap(),
        ]);
        assert!(ok, "{e}");
    }
    let merged = dir.join("m.csv");
    let m = merged.to_str().unwrap();
    let one_line_error = |args: &[&str], says: &str| {
        let (ok, _, e) = svasim(args);
        assert!(!ok);
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.starts_with("error: ") && e.contains(says), "{e}");
        assert!(!merged.exists(), "a refused merge wrote {m}");
    };
    one_line_error(&["merge", m, &shard(1), &shard(2)], "shard 3/3 is missing");
    one_line_error(
        &["merge", m, &shard(1), &shard(2), &shard(2), &shard(3)],
        "shard 2/3 given twice",
    );
    // A shard whose summary is not there did not finish.
    std::fs::remove_file(o.join("spasm_elbow.population.shard-3-of-3.json")).unwrap();
    one_line_error(
        &["merge", m, &shard(1), &shard(2), &shard(3)],
        "no readable summary beside it",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn population_refuses_bad_input_on_one_line_in_check_and_population() {
    let dir = scratch("population_bad");
    let base = std::fs::read_to_string(scenario_copy(
        &dir,
        "scenarios/spasm_elbow.toml",
        &[("duration_s = 1.5", "duration_s = 0.05")],
    ))
    .unwrap();
    for (i, (from, to, key, says)) in [
        // An unknown key of the table, and a sampled key that the scenario does not have.
        (
            "size = 200",
            "size = 200\nsizes = 3",
            "population",
            "unknown field `sizes`",
        ),
        (
            "key = \"patient.mass_kg\"",
            "key = \"patient.mass\"",
            "patient",
            "unknown field `mass`",
        ),
        // Wrong types, NaN, bounds.
        (
            "size = 200",
            "size = \"ten\"",
            "population.size",
            "invalid type",
        ),
        (
            "size = 200",
            "size = 0",
            "population.size",
            "from 1 to 100000",
        ),
        ("sd = 13.0", "sd = nan", "population.parameter[1].sd", "NaN"),
        (
            "sd = 13.0",
            "sd = 13.0\nvalues = [1]",
            "population.parameter[1].values",
            "not a parameter of distribution 'normal'",
        ),
        (
            "low = 45.0\n",
            "",
            "population.parameter[1].low",
            "required by distribution 'normal'",
        ),
        (
            "high = 120.0",
            "high = 44.0",
            "population.parameter[1].high",
            "must be above low",
        ),
        ("seed = 15", "seed = -1", "population.seed", "from 0"),
        (
            "actuators = [\"sva\", \"stiff\", \"sea\"]",
            "actuators = [\"sva\", \"sva\"]",
            "population.actuators[1]",
            "given twice",
        ),
        // A sampled value that the scenario refuses: the run and its values are named.
        (
            "low = 0.2",
            "low = -0.5",
            "population run",
            "patient.behaviours[0].onset_s=-",
        ),
        // An index past the array.
        (
            "behaviours[0].onset_s",
            "behaviours[3].onset_s",
            "population.parameter[5].key",
            "has 1 entries",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(base.contains(from), "{from}");
        let text = base.replacen(from, to, 1);
        let path = write(&dir, &format!("bad{i}.toml"), &text);
        let p = path.to_str().unwrap();
        for cmd in ["check", "population"] {
            let out = dir.join("out");
            let args = match cmd {
                "check" => vec![cmd, p],
                _ => vec![cmd, p, "--out", out.to_str().unwrap()],
            };
            let (ok, stdout, e) = svasim(&args);
            let e = if cmd == "check" { stdout + &e } else { e };
            assert!(!ok, "{cmd} {to}: accepted");
            let line = e
                .lines()
                .find(|l| l.starts_with("error: "))
                .unwrap_or_else(|| panic!("{cmd} {to}: {e}"));
            assert!(
                line.contains(&format!("{p}: ")) && line.contains(key) && line.contains(says),
                "{cmd} {to}: {line}"
            );
            assert!(!e.contains("panicked"), "{e}");
        }
        assert!(!dir.join("out").exists(), "{to}: something was written");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_shards_merge_into_the_whole_sweep_and_a_reference_is_not_sharded() {
    let dir = scratch("sweep_shards");
    // The thesis damper grid (9 points) at 0.3 s, without its reference table.
    let scn = scenario_copy(
        &dir,
        "scenarios/thesis_damper_grid.toml",
        &[
            ("duration_s = 2.0", "duration_s = 0.3"),
            ("reference = \"thesis_table4\"\n", ""),
        ],
    );
    let s = scn.to_str().unwrap();
    let o = |d: &str| dir.join(d).to_str().unwrap().to_string();
    let (ok, _, e) = svasim(&["sweep", s, "--out", &o("whole")]);
    assert!(ok, "{e}");
    let mut shards = Vec::new();
    for k in [2, 1] {
        let (ok, _, e) = svasim(&[
            "sweep",
            s,
            "--shard",
            &format!("{k}/2"),
            "--out",
            &o("parts"),
        ]);
        assert!(ok, "{e}");
        shards.push(o(&format!(
            "parts/thesis_damper_grid.sweep.shard-{k}-of-2.csv"
        )));
    }
    let merged = o("merged/thesis_damper_grid.sweep.csv");
    let (ok, stdout, e) = svasim(&["merge", &merged, &shards[0], &shards[1]]);
    assert!(ok, "{e}");
    assert!(stdout.contains("merged 2 shards, 9 points"), "{stdout}");
    // The table byte for byte.
    let f = "thesis_damper_grid.sweep.csv";
    assert!(
        std::fs::read(dir.join("whole").join(f)).unwrap()
            == std::fs::read(dir.join("merged").join(f)).unwrap(),
        "{f} differs"
    );
    // The summary's numbers went through serde_json's parser, which may round the last
    // digit (without its float_roundtrip feature): equal to 2 ulp.
    let json = |d: &str| -> serde_json::Value {
        serde_json::from_slice(
            &std::fs::read(dir.join(d).join("thesis_damper_grid.sweep.json")).unwrap(),
        )
        .unwrap()
    };
    assert_close(&json("whole"), &json("merged"), "");
    let (ok, _, e) = svasim(&["merge", &merged, &shards[0]]);
    assert!(!ok && e.contains("shard 1/2 is missing"), "{e}");
    // With its reference, the grid is one table: not sharded.
    let (ok, _, e) = svasim(&[
        "sweep",
        "scenarios/thesis_damper_grid.toml",
        "--shard",
        "1/2",
        "--out",
        &o("ref"),
    ]);
    assert!(!ok && e.contains("sweep.reference: --shard"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

fn assert_close(a: &serde_json::Value, b: &serde_json::Value, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{at}"
            );
            for (k, v) in x {
                assert_close(v, &y[k], &format!("{at}.{k}"));
            }
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (v, w)) in x.iter().zip(y).enumerate() {
                assert_close(v, w, &format!("{at}[{i}]"));
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!(
                (x - y).abs() <= 2.0 * f64::EPSILON * x.abs().max(y.abs()),
                "{at}: {x} vs {y}"
            );
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}
