//! `hierrel schema`: the JSON Schemas of the files hierrel reads.

use anyhow::Result;
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// `hierrel schema WHAT`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SchemaKind {
    /// A generation request (`hierrel generate --request FILE`).
    Request,
}

/// The arguments of `hierrel schema`.
#[derive(clap::Args)]
pub struct SchemaArgs {
    /// Which schema: request.
    #[arg(value_enum)]
    what: SchemaKind,
    /// Write it here (atomically) instead of printing it.
    #[arg(long)]
    out: Option<PathBuf>,
}

/// Prints or writes the schema asked for.
pub fn run(a: SchemaArgs) -> Result<()> {
    let text = match a.what {
        SchemaKind::Request => hierrel_config::request::request_schema(),
    };
    match a.out {
        Some(p) => sio::atomic_write(&p, text.as_bytes())?,
        None => print!("{text}"),
    }
    Ok(())
}
