//! `hh4b inspect FILE`: the columns, types and entries of a ROOT or Parquet file, and its
//! first events, read through the same sources a job uses.

use anyhow::{Context, Result, bail};
use hh4b_framework::arrow::array::{Array, AsArray, RecordBatch};
use hh4b_framework::arrow::util::display::{ArrayFormatter, FormatOptions};
use hh4b_framework::report::Table;
use hh4b_framework::{BuildContext, Configurable, Source};
use hh4b_modules::io::parquet_source::ParquetSourceParams;
use hh4b_modules::io::root_source::RootSourceParams;
use hh4b_modules::io::{ParquetSource, RootSource};
use hh4b_rootio::RootTree;
use std::io::Read;
use std::path::Path;

/// List entries shown per column of an event; the rest are counted.
const LIST_ITEMS: usize = 6;

/// The kinds of file it reads, by their first bytes.
enum Format {
    Root,
    Parquet,
}

fn format_of(path: &Path) -> Result<Format> {
    let mut magic = [0u8; 4];
    std::fs::File::open(path)
        .and_then(|mut f| f.read_exact(&mut magic))
        .with_context(|| format!("cannot read {}", path.display()))?;
    match &magic {
        b"root" => Ok(Format::Root),
        b"PAR1" => Ok(Format::Parquet),
        _ => bail!("{} is neither a ROOT nor a Parquet file", path.display()),
    }
}

/// Prints the schema report and the first `events` events of `path`.
/// The arguments of `hh4b inspect`.
#[derive(clap::Args)]
pub struct InspectArgs {
    /// A ROOT or Parquet file.
    file: std::path::PathBuf,
    /// Events to show.
    #[arg(short = 'n', long, default_value_t = 3)]
    events: usize,
    /// The TTree of a ROOT file [default: `tree`, or the file's only tree (Delphes writes
    /// `Delphes`)].
    #[arg(long)]
    tree: Option<String>,
}

/// `hh4b inspect ...`.
pub fn execute(a: InspectArgs) -> Result<()> {
    inspect(&a.file, a.tree.as_deref(), a.events)
}

/// The default tree of a ROOT file: the ntupler's `tree` where there is one, else the file's
/// only tree; several others are an error that lists them.
fn default_tree(path: &Path) -> Result<String> {
    let names = hh4b_rootio::tree_names(path)?;
    match names.as_slice() {
        [only] => Ok(only.clone()),
        _ if names.iter().any(|n| n == "tree") => Ok("tree".into()),
        [] => bail!("{}: no TTree in this file", path.display()),
        _ => bail!(
            "{}: trees {}; name one with --tree",
            path.display(),
            names.join(", ")
        ),
    }
}

fn inspect(path: &Path, tree: Option<&str>, events: usize) -> Result<()> {
    let files = vec![path.display().to_string()];
    let ctx = BuildContext {
        label: "source".into(),
        out_dir: std::env::temp_dir(),
    };
    let mut source: Box<dyn Source> = match format_of(path)? {
        Format::Root => {
            let tree = match tree {
                Some(t) => t.to_string(),
                None => default_tree(path)?,
            };
            print_branches(&RootTree::open(path, &tree)?);
            let params = RootSourceParams {
                files,
                tree,
                columns: None,
                on_bad_file: Default::default(),
            };
            Box::new(RootSource::build(params, &ctx)?)
        }
        Format::Parquet => {
            let params = ParquetSourceParams {
                files,
                columns: None,
                on_bad_file: Default::default(),
            };
            let source = ParquetSource::build(params, &ctx)?;
            let mut t = Table::new(&["column", "type"]);
            for f in source.schema().fields() {
                t.row(vec![f.name().clone(), type_name(f.data_type())]);
            }
            println!("{} (Parquet): {} entries", path.display(), entries(&source));
            print!("{}", t.render());
            Box::new(source)
        }
    };
    let mut shown = 0;
    while shown < events {
        let Some(batch) = source.next_batch(events - shown)? else {
            break;
        };
        let batch = batch.materialize()?;
        print_events(&batch, shown)?;
        shown += batch.num_rows();
    }
    Ok(())
}

fn entries(source: &dyn Source) -> String {
    source
        .total_events()
        .map_or_else(|| "unknown".into(), |n| n.to_string())
}

fn type_name(dt: &hh4b_framework::arrow::datatypes::DataType) -> String {
    hh4b_framework::column::type_name(dt)
}

/// The branches of a tree: ROOT type and the column each becomes (or why it cannot be read).
fn print_branches(tree: &RootTree) {
    println!(
        "{} (ROOT): tree '{}', {} entries",
        tree.path().display(),
        tree.name(),
        tree.entries()
    );
    let mut t = Table::new(&["branch", "ROOT type", "column type"]);
    for b in tree.branches() {
        let column = match &b.layout {
            Ok(layout) => type_name(&layout.data_type()),
            Err(why) => format!("not read: {why}"),
        };
        t.row(vec![b.name.clone(), b.type_name.clone(), column]);
    }
    print!("{}", t.render());
}

/// One block per event: `column = value`, lists shortened to their first entries.
fn print_events(batch: &RecordBatch, first: usize) -> Result<()> {
    let options = FormatOptions::default();
    let schema = batch.schema();
    let width = schema
        .fields()
        .iter()
        .map(|f| f.name().len())
        .max()
        .unwrap_or(0);
    for row in 0..batch.num_rows() {
        println!("\nevent {}:", first + row);
        for (field, column) in schema.fields().iter().zip(batch.columns()) {
            let value = match column.as_list_opt::<i32>() {
                Some(list) => {
                    let items = list.value(row);
                    let shown = items.slice(0, items.len().min(LIST_ITEMS));
                    let f = ArrayFormatter::try_new(shown.as_ref(), &options)?;
                    let mut text: Vec<String> =
                        (0..shown.len()).map(|i| f.value(i).to_string()).collect();
                    if items.len() > LIST_ITEMS {
                        text.push(format!("… ({} values)", items.len()));
                    }
                    format!("[{}]", text.join(", "))
                }
                None => ArrayFormatter::try_new(column.as_ref(), &options)?
                    .value(row)
                    .to_string(),
            };
            println!("  {:width$} = {value}", field.name());
        }
    }
    Ok(())
}
