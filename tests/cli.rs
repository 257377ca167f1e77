//! End-to-end tests of the `hh4b` binary on its configs.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

use common::{hh4b, text};

fn generate(dir: &Path, process: &str, events: u32, threads: u32) -> PathBuf {
    let file = dir.join(format!("{process}-{events}-{threads}.parquet"));
    let o = hh4b(&[
        "generate",
        "--process",
        process,
        "-n",
        &events.to_string(),
        "--seed",
        "7",
        "-o",
        file.to_str().unwrap(),
        "--threads",
        &threads.to_string(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    file
}

#[test]
fn skim_is_identical_for_one_and_two_threads_and_reports_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let mut skims = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("t{threads}"));
        let o = hh4b(&[
            "run",
            "configs/skim.toml",
            "--threads",
            threads,
            "-s",
            "source.events=3000",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        let printed = text(&o);
        assert!(
            printed.contains("TrigReport: 3000 events read"),
            "{printed}"
        );
        assert!(printed.contains("TimeReport:"), "{printed}");
        let trig: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("trig_report.json")).unwrap()).unwrap();
        assert_eq!(trig["events_read"], 3000);
        let time: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("time_report.json")).unwrap()).unwrap();
        assert_eq!(time["modules"][0]["label"], "source");
        skims.push(std::fs::read(out.join("skim.parquet")).unwrap());
    }
    assert!(skims[0].len() > 1000);
    assert!(skims[0] == skims[1], "skims differ between 1 and 2 threads");
}

#[test]
fn validate_names_every_mistake_with_its_module() {
    let o = hh4b(&["validate", "tests/configs/bad_names.toml"]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(
        t.contains("module 'ht' (Cut): unknown parameter 'colum' (did you mean 'column'?)"),
        "{t}"
    );
    assert!(
        t.contains("module 'jets' (AntiKtt): unknown module type 'AntiKtt'"),
        "{t}"
    );
    assert!(t.contains("module 'busy' (Cut): consumes column 'nparticles.n', which neither the source nor any producer provides"), "{t}");
    let o = hh4b(&["validate", "configs/skim.toml"]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn generate_gives_the_same_bytes_for_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let a = std::fs::read(generate(dir.path(), "qcd", 700, 1)).unwrap();
    let b = std::fs::read(generate(dir.path(), "qcd", 700, 2)).unwrap();
    assert!(a == b);
}

fn parquet_skim(dir: &Path, input: &Path, extra: &[&str]) -> (Output, PathBuf) {
    let out = dir.join("out");
    let config = dir.join("read.toml");
    std::fs::write(
        &config,
        format!(
            "[process]\nname = 'read'\nbatch_size = 100\n[source]\ntype = 'ParquetSource'\nfiles = [{:?}]\n\
             [modules.ht]\ntype = 'Cut'\ncolumn = 'pfcand_sum_HT'\nmin = 100.0\n\
             [modules.skim]\ntype = 'ParquetOutput'\nfile = 'skim.parquet'\nselect_events = ['p']\n\
             [paths]\np = ['ht']\n[endpaths]\ne = ['skim']\n",
            input.to_str().unwrap()
        ),
    )
    .unwrap();
    let mut args = vec![
        "run",
        config.to_str().unwrap(),
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    (hh4b(&args), out)
}

#[test]
fn parquet_round_trip_and_bad_files_give_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let input = generate(dir.path(), "hh4b", 500, 1);
    let (o, out) = parquet_skim(dir.path(), &input, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(out.join("skim.parquet").exists());

    // A truncated file: the footer is gone.
    let bytes = std::fs::read(&input).unwrap();
    let truncated = dir.path().join("truncated.parquet");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    std::fs::remove_dir_all(&out).unwrap();
    let (o, out) = parquet_skim(dir.path(), &truncated, &["-s", "process.name=x"]);
    let t = text(&o);
    assert!(!o.status.success());
    assert!(
        t.contains("truncated.parquet is not a readable Parquet file"),
        "{t}"
    );
    assert!(!t.contains("panicked") && !t.contains("backtrace"), "{t}");
    assert_eq!(t.trim().lines().count(), 1, "{t}");
    assert!(!out.join("skim.parquet").exists());

    // Corrupted data pages: the job fails mid-run and leaves no output behind.
    let mut corrupt = bytes.clone();
    for b in &mut corrupt[bytes.len() / 4..bytes.len() / 2] {
        *b = 0x5a;
    }
    let corrupted = dir.path().join("corrupted.parquet");
    std::fs::write(&corrupted, &corrupt).unwrap();
    std::fs::remove_dir_all(&out).ok();
    let (o, out) = parquet_skim(dir.path(), &corrupted, &[]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("corrupted.parquet, row group"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    let left: Vec<_> = std::fs::read_dir(&out)
        .map(|d| d.flatten().map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn missing_and_mistyped_columns_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let input = generate(dir.path(), "ttbar", 50, 1);
    let config = dir.path().join("c.toml");
    std::fs::write(
        &config,
        format!(
            "[process]\nname = 'c'\n[source]\ntype = 'ParquetSource'\nfiles = [{:?}]\ncolumns = ['part_px', 'part_energyy']\n\
             [modules.byname]\ntype = 'Cut'\ncolumn = 'process'\nmin = 1.0\n[paths]\np = ['byname']\n",
            input.to_str().unwrap()
        ),
    )
    .unwrap();
    let t = text(&hh4b(&["validate", config.to_str().unwrap()]));
    assert!(
        t.contains("has no column 'part_energyy' (did you mean 'part_energy'?)"),
        "{t}"
    );
    std::fs::write(
        &config,
        format!(
            "[process]\nname = 'c'\n[source]\ntype = 'ParquetSource'\nfiles = [{:?}]\n\
             [modules.byname]\ntype = 'Cut'\ncolumn = 'process'\nmin = 1.0\n[paths]\np = ['byname']\n",
            input.to_str().unwrap()
        ),
    )
    .unwrap();
    let t = text(&hh4b(&["validate", config.to_str().unwrap()]));
    assert!(
        t.contains(
            "module 'byname' (Cut): consumes column 'process' as a numeric scalar, but it is Utf8"
        ),
        "{t}"
    );
}

#[test]
fn describe_lists_types_and_documents_parameters() {
    let t = text(&hh4b(&["describe"]));
    for name in [
        "ToySource",
        "ParquetSource",
        "Cut",
        "Multiplicity",
        "ColumnSummary",
        "ParquetOutput",
    ] {
        assert!(t.contains(name), "{t}");
    }
    let t = text(&hh4b(&["describe", "ParquetOutput"]));
    assert!(
        t.contains("zstd_level") && t.contains("3") && t.contains("select_events"),
        "{t}"
    );
    let o = hh4b(&["describe", "Cutt"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("did you mean 'Cut'?"));
}

// ROOT input: `hh4b inspect`, `RootSource` with schema mapping, and the triggers on an
// ntuple's own jets (fixtures of hh4b-rootio, rootio/scripts/make_fixtures.py).

const UPROOT: &str = "rootio/tests/data/ntuple_uproot.root";
/// The repository root: a config file written elsewhere names its inputs from there.
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

#[test]
fn inspect_shows_columns_types_entries_and_first_events_of_root_and_parquet() {
    let o = hh4b(&["inspect", UPROOT, "-n", "2"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("ntuple_uproot.root (ROOT): tree 'tree', 300 entries"),
        "{t}"
    );
    assert!(
        t.contains("part_px") && t.contains("float[]") && t.contains("List<Float32>"),
        "{t}"
    );
    assert!(t.contains("event 1:") && !t.contains("event 2:"), "{t}");
    assert!(t.contains("values)]"), "long lists are shortened: {t}");

    let o = hh4b(&["inspect", "rootio/tests/data/ntuple_vector.root", "-n", "1"]);
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("vector<float>") && t.contains("event 0:"),
        "{t}"
    );

    let o = hh4b(&["inspect", "rootio/tests/data/ntuple.parquet", "-n", "1"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("ntuple.parquet (Parquet): 300 entries") && t.contains("jet_sophonAK4_probB"),
        "{t}"
    );
}

#[test]
fn inspect_errors_name_the_file_and_never_panic() {
    let o = hh4b(&["inspect", UPROOT, "--tree", "Events"]);
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("ntuple_uproot.root: no tree 'Events' (its trees: tree)"),
        "{t}"
    );
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.root");
    let bytes = std::fs::read(UPROOT).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let o = hh4b(&["inspect", cut.to_str().unwrap()]);
    let t = text(&o);
    assert!(
        !o.status.success() && t.contains("cut.root: truncated"),
        "{t}"
    );
    let o = hh4b(&["inspect", "Cargo.toml"]);
    assert!(text(&o).contains("Cargo.toml is neither a ROOT nor a Parquet file"));
    for o in [
        hh4b(&["inspect", UPROOT, "--tree", "Events"]),
        hh4b(&["inspect", cut.to_str().unwrap()]),
    ] {
        assert!(!text(&o).contains("panicked"), "{}", text(&o));
    }
}

fn mapped_config(dir: &Path, source: &str) -> String {
    let path = dir.join("job.toml");
    let text = format!(
        "[process]\nname = 'mapped'\n[source]\n{source}\n\
         [modules.summary]\ntype = 'ColumnSummary'\ncolumns = ['n', 'ht']\n\
         [endpaths]\ne = ['summary']\n"
    );
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn sources_rename_and_cast_columns_checked_before_the_first_event() {
    let dir = tempfile::tempdir().unwrap();
    let good = mapped_config(
        dir.path(),
        &format!(
            "type = 'RootSource'\nfiles = ['{ROOT}/{UPROOT}']\nrename = {{ n = 'npart', ht = 'HT' }}\ncast = {{ n = 'int64', ht = 'float64' }}"
        ),
    );
    let o = hh4b(&[
        "run",
        &good,
        "--out",
        dir.path().join("out").to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let summary = std::fs::read_to_string(dir.path().join("out/summary.json")).unwrap();
    assert!(
        summary.contains("\"ht\"") && summary.contains("\"n\""),
        "{summary}"
    );

    let bad = mapped_config(
        dir.path(),
        &format!(
            "type = 'ParquetSource'\nfiles = ['{ROOT}/rootio/tests/data/ntuple.parquet']\nrename = {{ n = 'npar', ht = 'HT' }}\ncast = {{ ht = 'float' }}"
        ),
    );
    let o = hh4b(&["validate", &bad]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("source (ParquetSource): rename: the source has no column 'npar'"),
        "{t}"
    );
    assert!(
        t.contains("cast: column 'ht': unknown type 'float' (did you mean 'float64'?)"),
        "{t}"
    );
}

/// The events read and each path's passed count, from the TrigReport a run wrote into `out`.
fn paths_passed(out: &Path) -> (u64, std::collections::HashMap<String, u64>) {
    let trig: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("trig_report.json")).unwrap()).unwrap();
    let passed = trig["paths"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|p| Some((p["name"].as_str()?.to_string(), p["passed"].as_u64()?)))
        .collect();
    (trig["events_read"].as_u64().unwrap(), passed)
}

#[test]
fn the_papers_triggers_on_ntuple_jets_match_the_ntuplers_flags() {
    let dir = tempfile::tempdir().unwrap();
    let o = hh4b(&[
        "run",
        "configs/ntuple_trigger.toml",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (events, passed) = paths_passed(dir.path());
    assert_eq!(events, 300);
    assert!(passed["p4j"] > 10, "{passed:?}");
    assert_eq!(passed["p4j"], passed["ntupler_4j"], "{passed:?}");
}

// Raw Delphes output (../shared/data/delphes, written by C++ ROOT 6.18) and the paper's
// ntuple with its ntupler's types (rootio/scripts/make_paper_ntuple_fixture.py).

#[test]
fn inspect_lists_the_members_of_delphes_collections_with_their_types() {
    let file = common::shared("data/delphes/events_delphes_higgs2p_example.root");
    // Without --tree: the file's only tree, Delphes' `Delphes`.
    let o = hh4b(&["inspect", file.to_str().unwrap(), "-n", "1"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("tree 'Delphes', 10 entries"), "{t}");
    let row = |branch: &str| {
        t.lines()
            .find(|l| l.split_whitespace().next() == Some(branch))
            .unwrap_or_else(|| panic!("no row for {branch}: {t}"))
            .to_string()
    };
    let pt = row("ParticleFlowCandidate.PT");
    assert!(
        pt.contains("float[]") && pt.contains("List<Float32>"),
        "{pt}"
    );
    assert!(row("Particle.PID").contains("List<Int32>"));
    let refs = row("ParticleFlowCandidate.Particles");
    assert!(
        refs.contains("TRefArray[]") && refs.contains("List<List<UInt32>>"),
        "{refs}"
    );
    let groomed = row("JetPUPPIAK8.SoftDroppedP4[5]");
    assert!(
        groomed.contains("TLorentzVector[5]") && groomed.contains("List<List<Float64>>"),
        "{groomed}"
    );
    assert!(row("JetPUPPIAK8.Tau[5]").contains("not read"));
    assert!(t.contains("event 0:"), "{t}");
}

#[test]
fn an_unsupported_delphes_member_fails_validation_naming_branch_and_type() {
    let file = common::shared("data/delphes/events_delphes_higgs2p_example.root");
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("refs.toml");
    std::fs::write(
        &config,
        format!(
            "[process]\nname = \"refs\"\n\n\
             [source]\ntype = \"RootSource\"\nfiles = [{file:?}]\ntree = \"Delphes\"\n\
             columns = [\"Vertex.Z\", \"JetPUPPIAK8.Tau[5]\"]\n\n\
             [modules.z]\ntype = \"ColumnSummary\"\ncolumns = [\"Vertex.Z\"]\n\n\
             [endpaths]\nsummary = [\"z\"]\n"
        ),
    )
    .unwrap();
    let o = hh4b(&["validate", config.to_str().unwrap()]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("branch 'JetPUPPIAK8.Tau[5]'") && t.contains("'float[5]' is a fixed array"),
        "{t}"
    );
}

/// The fixture `configs/ntuple_trigger.toml` and `configs/ntuple_part.toml` read (without
/// casts) has the ntupler's types.
#[test]
fn the_ntupler_typed_fixture_has_the_ntuplers_types() {
    let o = hh4b(&["inspect", "rootio/tests/data/ntuple_paper.root", "-n", "0"]);
    let t = text(&o);
    for (branch, cpp) in [
        ("jet_nparticles", "vector<float>"),
        ("pass_selection", "int32_t"),
        ("process_index", "int32_t"),
        ("gen_weight", "vector<float>"),
    ] {
        let line = t
            .lines()
            .find(|l| l.split_whitespace().next() == Some(branch))
            .unwrap_or_else(|| panic!("no {branch}: {t}"));
        assert!(line.contains(cpp), "{line}");
    }
    assert!(!t.lines().any(|l| l.starts_with("weight ")), "{t}");

    // The ParT chain on it, its 4j3b trigger on the ntuple's jets and scores as the ntupler's flag.
    let dir = tempfile::tempdir().unwrap();
    let o = hh4b(&[
        "run",
        "configs/ntuple_part.toml",
        "--quiet",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let (_, passed) = paths_passed(dir.path());
    assert!(passed["p4j3b"] > 5, "{passed:?}");
    assert_eq!(passed["p4j3b"], passed["ntupler_4j3b"], "{passed:?}");
    assert!(dir.path().join("part.parquet").is_file());

    // Its yields, each event weighed by the ntupler's generator weight (the first element of
    // the list gen_weight, 1 for every fixture event): σ·L / Σw = 0.03 pb · 450 000 pb⁻¹ / 300
    // = 45 per event kept.
    let samples = dir.path().join("samples.toml");
    std::fs::write(
        &samples,
        "luminosity_fb = 450\n[[sample]]\nname = 'fixture'\nfiles = ['part.parquet']\n\
         xsec_pb = 0.03\nsum_weights = 300\nevent_weight = 'gen_weight'\nkind = 'signal'\n",
    )
    .unwrap();
    let o = hh4b(&[
        "yields",
        "--samples",
        samples.to_str().unwrap(),
        "--sql",
        "SELECT COUNT(*) AS events, SUM(weight) AS yield FROM events",
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let kept = passed["p4j3b"];
    let expected = format!("events,yield\n{kept},{:.1}\n", 45.0 * kept as f64);
    assert!(
        text(&o).contains(&expected),
        "{}\nexpected {expected}",
        text(&o)
    );
}
