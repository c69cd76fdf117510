//! `wingdyn plot`: PNG time histories of one or two output files.
use super::Failure;

#[cfg(feature = "plot")]
pub(crate) fn plot(
    file: &str,
    other: Option<String>,
    output: Option<String>,
) -> Result<(), Failure> {
    use std::path::{Path, PathBuf};
    let mut paths = vec![PathBuf::from(file)];
    paths.extend(other.clone().map(PathBuf::from));
    let dir = match output {
        Some(d) => PathBuf::from(d),
        None => Path::new(file)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default(),
    };
    let dir = if dir.as_os_str().is_empty() {
        PathBuf::from(".")
    } else {
        dir
    };
    let r = if other.is_none() && wingdyn::io::envelope_plot::is_sweep_file(&paths[0]) {
        wingdyn::io::envelope_plot::plot_envelope(&paths[0], &dir)?
    } else {
        wingdyn::io::plot::plot_files(&paths, &dir)?
    };
    for n in &r.notes {
        out!("note: {n}");
    }
    for p in &r.written {
        out!("wrote {}", p.display());
    }
    Ok(())
}

#[cfg(not(feature = "plot"))]
pub(crate) fn plot(
    _file: &str,
    _other: Option<String>,
    _output: Option<String>,
) -> Result<(), Failure> {
    Err("built without the plot feature".to_string().into())
}
