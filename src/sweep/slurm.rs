//! A sweep on a Slurm cluster: a job array with one point per task (`wingdyn sweep
//! DIR --point $SLURM_ARRAY_TASK_ID`, the command a local sweep runs for each
//! point), and a merge job that waits for it (`afterany`, so the merged file also
//! records the points that failed). The scripts are written into `DIR/slurm/`;
//! `submit.sh` there submits both, as `--submit` does.
use std::path::{Path, PathBuf};
use std::process::Command;

use super::folder::{PointState, SweepFolder};
use super::SweepError;
use crate::case::memory_estimate_mb;

/// Resources and placement of the job array.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// The wingdyn executable on the cluster's nodes (default: this one).
    pub exe: PathBuf,
    /// `--partition`.
    pub partition: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// `--time` per point, Slurm's format (`HH:MM:SS`, `D-HH:MM:SS`).
    pub time: String,
    /// `--mem` per point, MB (default: the case's estimate, [`memory_estimate_mb`]).
    pub mem_mb: Option<u64>,
    /// At most this many points at once (`--array=...%M`).
    pub max_running: Option<usize>,
}

/// The scripts written.
#[derive(Debug, Clone)]
pub struct SlurmScripts {
    /// The job array.
    pub array: PathBuf,
    /// The merge job.
    pub merge: PathBuf,
    /// Submits both.
    pub submit: PathBuf,
    /// Points in the array (those not complete).
    pub points: usize,
}

/// Quote `s` for bash.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// `0-3,7,9-11`: Slurm's array index list.
fn index_list(points: &[usize]) -> String {
    let mut parts: Vec<String> = Vec::new();
    let mut i = 0;
    while i < points.len() {
        let mut j = i;
        while j + 1 < points.len() && points[j + 1] == points[j] + 1 {
            j += 1;
        }
        parts.push(if i == j {
            points[i].to_string()
        } else {
            format!("{}-{}", points[i], points[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

fn absolute(p: &Path) -> Result<PathBuf, SweepError> {
    p.canonicalize().map_err(|e| SweepError::folder(p, e))
}

/// Write the scripts for the points of `folder` that are not complete.
pub fn write_scripts(
    folder: &SweepFolder,
    opts: &SlurmOptions,
) -> Result<SlurmScripts, SweepError> {
    let dir = absolute(&folder.dir)?;
    let exe = absolute(&opts.exe)?;
    let todo: Vec<usize> = (0..folder.len())
        .filter(|&k| folder.state(k) != PointState::Completed)
        .collect();
    let mem = match opts.mem_mb {
        Some(m) => m,
        None => (0..folder.len())
            .map(|k| {
                memory_estimate_mb(
                    &std::fs::read_to_string(folder.case_path(k)).unwrap_or_default(),
                )
            })
            .max()
            .unwrap_or(256),
    };
    let width = folder.index_width();
    let slurm_dir = folder.dir.join("slurm");
    std::fs::create_dir_all(&slurm_dir).map_err(|e| SweepError::folder(&slurm_dir, e))?;
    let name = format!("wingdyn-{}", sanitize(&folder.manifest.name));
    let mut common = format!("#SBATCH --time={}\n", opts.time);
    if let Some(p) = &opts.partition {
        common.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(a) = &opts.account {
        common.push_str(&format!("#SBATCH --account={a}\n"));
    }
    let limit = opts
        .max_running
        .map(|m| format!("%{m}"))
        .unwrap_or_default();
    let (d, x) = (dir.to_string_lossy(), exe.to_string_lossy());
    let array = format!(
        "#!/bin/bash\n\
         # The points of the wingdyn sweep in {d}, one per array task (docs/sweeps.md).\n\
         #SBATCH --job-name={name}\n\
         #SBATCH --array={list}{limit}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --mem={mem}M\n\
         #SBATCH --output={d}/points/%{width}a.log\n\
         {common}\
         # The UVLM's threads: the task's cores.\n\
         export RAYON_NUM_THREADS=\"${{SLURM_CPUS_PER_TASK:-1}}\"\n\
         exec {exe} sweep {dq} --point \"$SLURM_ARRAY_TASK_ID\"\n",
        list = index_list(&todo),
        exe = quote(&x),
        dq = quote(&d),
    );
    let merge = format!(
        "#!/bin/bash\n\
         # Merges the points of the wingdyn sweep in {d} into {d}/sweep.h5, after the\n\
         # array (submit.sh makes it wait for the array, `afterany`).\n\
         #SBATCH --job-name={name}-merge\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --mem=512M\n\
         #SBATCH --output={d}/slurm/merge.log\n\
         {common}\
         exec {exe} merge {dq}\n",
        exe = quote(&x),
        dq = quote(&d),
    );
    let submit = "#!/bin/bash\n\
         # Submit the sweep's job array and its merge job (which waits for the array).\n\
         set -euo pipefail\n\
         cd \"$(dirname \"$0\")\"\n\
         array=$(sbatch --parsable points.sbatch)\n\
         array=${array%%;*}\n\
         merge=$(sbatch --parsable --dependency=afterany:\"$array\" merge.sbatch)\n\
         echo \"array job $array, merge job ${merge%%;*}\"\n"
        .to_string();
    let scripts = SlurmScripts {
        array: slurm_dir.join("points.sbatch"),
        merge: slurm_dir.join("merge.sbatch"),
        submit: slurm_dir.join("submit.sh"),
        points: todo.len(),
    };
    for (path, text) in [
        (&scripts.array, array),
        (&scripts.merge, merge),
        (&scripts.submit, submit),
    ] {
        std::fs::write(path, text).map_err(|e| SweepError::folder(path, e))?;
    }
    set_executable(&scripts.submit)?;
    Ok(scripts)
}

fn set_executable(p: &Path) -> Result<(), SweepError> {
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755))
        .map_err(|e| SweepError::folder(p, e))
}

/// A job name Slurm shows without quoting.
fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .take(40)
        .collect();
    s.trim_matches('-').to_string()
}

/// Submit the array and the merge job with `sbatch`; their job ids.
pub fn submit(scripts: &SlurmScripts) -> Result<(String, String), SweepError> {
    let sbatch = |args: &[&str]| -> Result<String, SweepError> {
        let out = Command::new("sbatch").args(args).output().map_err(|e| {
            SweepError::folder(
                &scripts.array,
                format!("cannot run sbatch ({e}): is Slurm on PATH?"),
            )
        })?;
        if !out.status.success() {
            return Err(SweepError::folder(
                &scripts.array,
                format!(
                    "sbatch failed: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ),
            ));
        }
        let id = String::from_utf8_lossy(&out.stdout);
        Ok(id.trim().split(';').next().unwrap_or_default().to_string())
    };
    let array = sbatch(&["--parsable", &scripts.array.to_string_lossy()])?;
    let dep = format!("--dependency=afterany:{array}");
    let merge = sbatch(&["--parsable", &dep, &scripts.merge.to_string_lossy()])?;
    Ok((array, merge))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_lists_compress_runs() {
        assert_eq!(index_list(&[0, 1, 2, 3, 7, 9, 10, 11]), "0-3,7,9-11");
        assert_eq!(index_list(&[5]), "5");
    }

    #[test]
    fn quoting_survives_quotes() {
        assert_eq!(quote("a'b c"), r"'a'\''b c'");
    }
}
