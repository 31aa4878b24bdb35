//! `haff completions <shell>` and `haff man`: shell completion scripts (clap_complete)
//! and roff man pages (clap_mangen), both generated from the command definition
//! [`super::command`], so they list exactly the flags `haff` accepts.

use crate::error::HaffError;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `haff completions`.
#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell, e.g. `haff completions bash > ~/.local/share/bash-completion/completions/haff`.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

/// Arguments of `haff man`.
#[derive(Debug, clap::Args)]
pub struct ManArgs {
    // The help text shows `<out>`-style placeholders, not HTML.
    #[allow(rustdoc::invalid_html_tags)]
    /// Directory to write haff.1 and haff-<subcommand>.1 into (e.g.
    /// ~/.local/share/man/man1); without it, haff.1 goes to stdout (`haff man | man -l -`).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Print the completion script.
pub fn run_completions(a: CompletionsArgs) -> anyhow::Result<()> {
    let mut cmd = super::command();
    let mut out = std::io::stdout().lock();
    clap_complete::generate(a.shell, &mut cmd, "haff", &mut out);
    out.flush()?;
    Ok(())
}

/// The man page of `cmd` (named `name`) as roff.
fn render(cmd: clap::Command) -> anyhow::Result<Vec<u8>> {
    let mut buf = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut buf)?;
    Ok(buf)
}

/// Print haff.1, or write every page into `--out`.
pub fn run_man(a: ManArgs) -> anyhow::Result<()> {
    let cmd = super::command();
    match a.out {
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(&render(cmd)?)?;
            out.flush()?;
        }
        Some(dir) => {
            let mut cmd = cmd;
            cmd.build();
            let mut written = vec![dir.join("haff.1")];
            crate::io::write_atomic(&written[0], &render(cmd.clone())?)?;
            for sub in cmd.get_subcommands() {
                let name = format!("haff-{}", sub.get_name());
                // clap names are 'static; this runs once per page of a short-lived process
                let page = sub.clone().name(&*Box::leak(name.clone().into_boxed_str()));
                let path = dir.join(format!("{name}.1"));
                crate::io::write_atomic(&path, &render(page)?).map_err(|e| match e {
                    HaffError::Io { context, source } => HaffError::Io {
                        context: format!("--out: {context}"),
                        source,
                    },
                    e => e,
                })?;
                written.push(path);
            }
            for p in written {
                println!("wrote {}", p.display());
            }
        }
    }
    Ok(())
}
