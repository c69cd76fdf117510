//! `wingdyn identify`: damping and frequency of the modes in an output file's time
//! histories (matrix pencil, `wingdyn::analysis::identify`), as a table or JSON.
use super::Failure;

/// The window and fit options of `wingdyn identify` (read only by the HDF5 build,
/// which can open the files they apply to).
#[cfg_attr(not(feature = "hdf5"), allow(dead_code))]
pub(crate) struct IdentifyArgs {
    pub channels: Vec<String>,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub every: usize,
    pub order: Option<usize>,
    pub json: bool,
}

#[cfg(feature = "hdf5")]
pub(crate) fn identify(file: &str, args: &IdentifyArgs) -> Result<(), Failure> {
    use wingdyn::analysis::identify::{identify, IdentifyOptions};
    let ch = wingdyn::io::channels::read_channels(std::path::Path::new(file), &args.channels)?;
    let (lo, hi) = window(&ch.time, args)?;
    let idx: Vec<usize> = (lo..=hi).step_by(args.every).collect();
    let dt = uniform_step(&ch.time, &idx)?;
    let values: Vec<Vec<f64>> = ch
        .values
        .iter()
        .map(|v| idx.iter().map(|&k| v[k]).collect())
        .collect();
    let opts = IdentifyOptions {
        order: args.order,
        ..IdentifyOptions::default()
    };
    let id = identify(&values, dt, &opts)?;
    let (t0, t1) = (ch.time[lo], ch.time[hi]);
    if args.json {
        let v = serde_json::json!({
            "file": file,
            "channels": ch.names,
            "window": [t0, t1],
            "dt": dt,
            "result": id,
        });
        out!("{v}");
        return Ok(());
    }
    out!(
        "{file}: {} channel(s) ({}), {t0} .. {t1} s, {} samples every {dt} s; order {}, residual {:.2e}",
        ch.names.len(),
        ch.names.join(", "),
        id.samples,
        id.order,
        id.residual
    );
    out!(
        "{:>4} {:>24} {:>24} {:>12}  largest amplitude",
        "mode",
        "frequency (Hz)",
        "damping ratio",
        "growth (1/s)"
    );
    for (i, m) in id.modes.iter().enumerate() {
        let (c, a) = m
            .amplitudes
            .iter()
            .enumerate()
            .fold((0, 0.0_f64), |b, (c, a)| if *a > b.1 { (c, *a) } else { b });
        out!(
            "{:>4} {:>12.5} +- {:<8.2e} {:>12.5} +- {:<8.2e} {:>12.4}  {:.3e} ({})",
            i + 1,
            m.frequency_hz,
            m.frequency_uncertainty_hz,
            m.damping_ratio,
            m.damping_uncertainty,
            m.growth_rate,
            a,
            ch.names[c]
        );
    }
    Ok(())
}

/// First and last sample of the window.
#[cfg(feature = "hdf5")]
fn window(time: &[f64], args: &IdentifyArgs) -> Result<(usize, usize), Failure> {
    let n = time.len();
    if n == 0 {
        return Err("the file has no records".into());
    }
    if args.every == 0 {
        return Err("invalid --every = 0: allowed a whole number >= 1".into());
    }
    let (t_first, t_last) = (time[0], time[n - 1]);
    let from = args.from.unwrap_or(t_first);
    let to = args.to.unwrap_or(t_last);
    if !(from.is_finite() && to.is_finite() && from < to) {
        return Err(format!(
            "invalid window --from {from} --to {to}: allowed from < to, within the records' {t_first} .. {t_last} s"
        )
        .into());
    }
    let lo = time.partition_point(|&t| t < from - 1e-12);
    let hi = time.partition_point(|&t| t <= to + 1e-12).saturating_sub(1);
    if lo >= n || hi <= lo {
        return Err(format!(
            "invalid window --from {from} --to {to}: it holds no records (the file's are {t_first} .. {t_last} s)"
        )
        .into());
    }
    Ok((lo, hi))
}

/// The sampling interval of the chosen records, which must be uniform.
#[cfg(feature = "hdf5")]
fn uniform_step(time: &[f64], idx: &[usize]) -> Result<f64, Failure> {
    let dt = time[idx[1.min(idx.len() - 1)]] - time[idx[0]];
    let uniform = idx
        .windows(2)
        .all(|w| ((time[w[1]] - time[w[0]]) - dt).abs() <= 1e-6 * dt);
    if dt > 0.0 && uniform {
        Ok(dt)
    } else {
        Err("the records in the window are not evenly spaced in time: the matrix pencil needs a uniform sampling".into())
    }
}

#[cfg(not(feature = "hdf5"))]
pub(crate) fn identify(_file: &str, _args: &IdentifyArgs) -> Result<(), Failure> {
    Err("this build has no HDF5 support (the `hdf5` feature): identify reads output files".into())
}
