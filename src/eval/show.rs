//! What a notebook shows: a Polars table as HTML, line plots and rates with their intervals as
//! SVG (plotters, its SVG backend), and the evcxr kernel's display protocol that puts either in
//! the cell's output (a `text/html` or `image/svg+xml` display, saved with the notebook). Outside
//! a notebook the same calls print the markup, so the suite's run of the notebooks' cells
//! exercises them.

use plotters::prelude::*;
use polars::prelude::{AnyValue, DataFrame};

use super::stats::Rate;
use crate::{Error, Result};

/// Rows of a table shown in full; a longer one shows its first and last rows and says how many.
pub const SHOWN_ROWS: usize = 40;

/// Puts `body` of MIME type `mime` in the cell's output (evcxr's display protocol; plain text on
/// standard output anywhere else).
pub fn display(mime: &str, body: &str) {
    println!("EVCXR_BEGIN_CONTENT {mime}\n{body}\nEVCXR_END_CONTENT");
}

/// Shows `df` as an HTML table in the cell's output.
pub fn show_table(df: &DataFrame) {
    display("text/html", &html_table(df));
}

/// Shows an SVG picture in the cell's output.
pub fn show_svg(svg: &str) {
    display("image/svg+xml", svg);
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn cell(v: &AnyValue) -> String {
    match v {
        AnyValue::String(s) => escape(s),
        AnyValue::StringOwned(s) => escape(s),
        AnyValue::Null => String::new(),
        AnyValue::Float64(x) => format!("{x:.4}"),
        AnyValue::Float32(x) => format!("{x:.4}"),
        other => escape(&other.to_string()),
    }
}

/// `df` as an HTML table (its shape, its column names and types, at most [`SHOWN_ROWS`] rows:
/// the first and last halves of a longer one); floats to 4 decimals.
pub fn html_table(df: &DataFrame) -> String {
    let columns = df.columns();
    let n = df.height();
    let rows: Vec<usize> = if n <= SHOWN_ROWS {
        (0..n).collect()
    } else {
        (0..SHOWN_ROWS / 2).chain(n - SHOWN_ROWS / 2..n).collect()
    };
    let mut html = format!("<div><small>shape: ({n}, {})</small>\n<table>\n<thead><tr>", columns.len());
    for c in columns {
        html.push_str(&format!(
            "<th>{}<br><small>{}</small></th>",
            escape(c.name()),
            escape(&c.dtype().to_string())
        ));
    }
    html.push_str("</tr></thead>\n<tbody>\n");
    for (k, &i) in rows.iter().enumerate() {
        if n > SHOWN_ROWS && k == SHOWN_ROWS / 2 {
            html.push_str(&format!("<tr><td colspan=\"{}\">&hellip;</td></tr>\n", columns.len()));
        }
        html.push_str("<tr>");
        for c in columns {
            let v = c.get(i).map(|v| cell(&v)).unwrap_or_default();
            html.push_str(&format!("<td>{v}</td>"));
        }
        html.push_str("</tr>\n");
    }
    html.push_str("</tbody>\n</table></div>");
    html
}

/// A results file (`experiments/results/*.csv`) as a table; a missing file, or one that is not
/// CSV, is an error naming it.
pub fn read_csv(path: impl AsRef<std::path::Path>) -> Result<DataFrame> {
    use polars::prelude::{CsvReadOptions, SerReader};
    let path = path.as_ref();
    if !path.is_file() {
        return Err(Error::invalid(format!("results file {}", path.display()), "does not exist"));
    }
    CsvReadOptions::default()
        .with_has_header(true)
        .try_into_reader_with_file_path(Some(path.to_path_buf()))
        .and_then(|r| r.finish())
        .map_err(Error::table(format!("results file {}", path.display())))
}

/// A numeric column of a results table as floats, whatever number type the CSV reader gave it
/// (a count reads as integers); a missing or non-numeric column is an error naming it.
pub fn numbers(df: &DataFrame, name: &str) -> Result<Vec<f64>> {
    use polars::prelude::DataType;
    let what = format!("results table: column {name}");
    let c = df.column(name).map_err(Error::table(what.clone()))?;
    if !c.dtype().is_primitive_numeric() {
        return Err(Error::invalid(what, format!("is {}, not numbers", c.dtype())));
    }
    let c = c.cast(&DataType::Float64).map_err(Error::table(what.clone()))?;
    crate::io::table::f64s(
        &DataFrame::new(c.len(), vec![c]).map_err(Error::table(what.clone()))?,
        name,
        &what,
    )
}

/// The rate of boolean column `outcome` of a trial table for each distinct value of the columns
/// `by` (in order of first appearance), pooled over the trials' `cluster` column (the object) by
/// [`Rate::pooled`]: one row per group with its columns, `n`, `rate`, `lo` and `hi`. A column
/// that is missing, or an outcome that is not boolean, is an error naming it.
pub fn pooled_rates(df: &DataFrame, by: &[&str], cluster: &str, outcome: &str) -> Result<DataFrame> {
    use polars::prelude::{Column, NamedFrom, Series};
    let groups = grouped_rates(df, by, cluster, outcome)?;
    let mut columns: Vec<Column> = by
        .iter()
        .enumerate()
        .map(|(j, b)| {
            Series::new((*b).into(), groups.iter().map(|(k, _)| k[j].clone()).collect::<Vec<_>>()).into()
        })
        .collect();
    columns.push(Series::new("n".into(), groups.iter().map(|(_, r)| r.n as u64).collect::<Vec<_>>()).into());
    for (name, f) in [("rate", (|r: &Rate| r.rate) as fn(&Rate) -> f64), ("lo", |r| r.lo), ("hi", |r| r.hi)] {
        columns.push(Series::new(name.into(), groups.iter().map(|(_, r)| f(r)).collect::<Vec<_>>()).into());
    }
    crate::io::table::frame(groups.len(), columns, "trial table")
}

/// [`pooled_rates`] as a list: each group's values of `by` and its pooled rate.
pub fn grouped_rates(
    df: &DataFrame,
    by: &[&str],
    cluster: &str,
    outcome: &str,
) -> Result<Vec<(Vec<String>, Rate)>> {
    let what = "trial table";
    let key_of = |name: &str| -> Result<Vec<String>> {
        let c = df.column(name).map_err(Error::table(format!("{what}: column {name}")))?;
        (0..df.height())
            .map(|i| c.get(i).map(|v| cell(&v)).map_err(Error::table(format!("{what}: column {name}"))))
            .collect()
    };
    let keys: Vec<Vec<String>> = by.iter().map(|b| key_of(b)).collect::<Result<_>>()?;
    let clusters = key_of(cluster)?;
    let outcomes = crate::io::table::bools(df, outcome, what)?;
    // Each group's key and its clusters' (name, successes, trials).
    type Clusters = Vec<(String, usize, usize)>;
    let mut groups: Vec<(Vec<String>, Clusters)> = Vec::new();
    for i in 0..df.height() {
        let key: Vec<String> = keys.iter().map(|k| k[i].clone()).collect();
        let g = match groups.iter().position(|(k, _)| *k == key) {
            Some(g) => g,
            None => {
                groups.push((key, Vec::new()));
                groups.len() - 1
            }
        };
        let members = &mut groups[g].1;
        let c = match members.iter().position(|(name, _, _)| *name == clusters[i]) {
            Some(c) => c,
            None => {
                members.push((clusters[i].clone(), 0, 0));
                members.len() - 1
            }
        };
        members[c].1 += usize::from(outcomes[i]);
        members[c].2 += 1;
    }
    Ok(groups
        .into_iter()
        .map(|(key, m)| (key, Rate::pooled(&m.iter().map(|&(_, k, n)| (k, n)).collect::<Vec<_>>(), 0)))
        .collect())
}

/// The rows of `df` whose column `name` reads `value` (as [`html_table`] shows it: a string
/// as itself, a null as empty); a missing column is an error naming it.
pub fn rows_where(df: &DataFrame, name: &str, value: &str) -> Result<DataFrame> {
    use polars::prelude::{BooleanChunked, NewChunkedArray};
    let what = format!("trial table: column {name}");
    let c = df.column(name).map_err(Error::table(what.clone()))?;
    let keep: Vec<bool> = (0..df.height())
        .map(|i| c.get(i).map(|v| cell(&v) == value))
        .collect::<std::result::Result<_, _>>()
        .map_err(Error::table(what.clone()))?;
    df.filter(&BooleanChunked::from_slice("keep".into(), &keep)).map_err(Error::table(what))
}

fn plot_error<E: std::error::Error + Send + Sync>(what: &str, e: DrawingAreaErrorKind<E>) -> Error {
    Error::invalid(format!("plot {what}"), e.to_string())
}

/// The range of `values` padded by 5% (a unit range about a single value; `(0, 1)` for none).
fn padded(values: impl Iterator<Item = f64>) -> Result<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values {
        if !v.is_finite() {
            return Err(Error::invalid("plot data", format!("holds {v}: every value must be finite")));
        }
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return Ok((0.0, 1.0));
    }
    let pad = if hi > lo { 0.05 * (hi - lo) } else { 0.5 };
    Ok((lo - pad, hi + pad))
}

/// A line plot of named `series` of `(x, y)` points, as SVG (640 x 400): `title`, the axes'
/// labels, a legend; the y axis logarithmic when `log_y` (every y must then be positive).
pub fn line_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
    log_y: bool,
) -> Result<String> {
    let points = || series.iter().flat_map(|(_, p)| p.iter().copied());
    let (x0, x1) = padded(points().map(|p| p.0))?;
    if log_y && points().any(|p| p.1 <= 0.0) {
        return Err(Error::invalid(format!("plot {title}"), "a logarithmic y axis needs every y above 0"));
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(title, e))?;
        let mut builder = ChartBuilder::on(&root);
        builder.caption(title, ("sans-serif", 18)).margin(12).x_label_area_size(40).y_label_area_size(60);
        let style = |i: usize| Palette99::pick(i).stroke_width(2);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .draw()
                    .map_err(|e| plot_error(title, e))?;
                for (i, (name, pts)) in series.iter().enumerate() {
                    chart
                        .draw_series(LineSeries::new(pts.iter().copied(), style(i)))
                        .map_err(|e| plot_error(title, e))?
                        .label(*name)
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style(i)));
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| plot_error(title, e))?;
            }};
        }
        if log_y {
            let (lo, hi) = points().fold((f64::INFINITY, 0.0f64), |(l, h), p| (l.min(p.1), h.max(p.1)));
            let (lo, hi) = if lo.is_finite() { (lo * 0.8, hi * 1.25) } else { (0.1, 1.0) };
            draw!(
                builder.build_cartesian_2d(x0..x1, (lo..hi).log_scale()).map_err(|e| plot_error(title, e))?
            );
        } else {
            let (y0, y1) = padded(points().map(|p| p.1))?;
            draw!(builder.build_cartesian_2d(x0..x1, y0..y1).map_err(|e| plot_error(title, e))?);
        }
        root.present().map_err(|e| plot_error(title, e))?;
    }
    Ok(svg)
}

/// Rates with their 95% intervals, one marker and bar per named rate on a 0-1 axis, as SVG
/// (640 x 400), each labelled with its rate and n.
pub fn rates_plot(title: &str, y_label: &str, rates: &[(&str, Rate)]) -> Result<String> {
    if rates.is_empty() {
        return Err(Error::invalid(format!("plot {title}"), "has no rate to show"));
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_error(title, e))?;
        let n = rates.len();
        let names: Vec<String> = rates.iter().map(|(name, _)| name.to_string()).collect();
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(-0.5f64..n as f64 - 0.5, 0.0f64..1.05)
            .map_err(|e| plot_error(title, e))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n)
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                    names[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .draw()
            .map_err(|e| plot_error(title, e))?;
        chart
            .draw_series(rates.iter().enumerate().map(|(i, (_, r))| {
                ErrorBar::new_vertical(
                    i as f64,
                    r.lo,
                    r.rate,
                    r.hi,
                    Palette99::pick(i).filled().stroke_width(2),
                    12,
                )
            }))
            .map_err(|e| plot_error(title, e))?;
        chart
            .draw_series(rates.iter().enumerate().map(|(i, (_, r))| {
                Text::new(format!("{:.2} (n={})", r.rate, r.n), (i as f64 + 0.08, r.rate), ("sans-serif", 13))
            }))
            .map_err(|e| plot_error(title, e))?;
        root.present().map_err(|e| plot_error(title, e))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::*;

    #[test]
    fn a_table_shows_its_names_values_and_a_long_ones_ends() {
        let df = df!("object" => ["a<b", "c"], "rate" => [0.5, 0.25]).unwrap();
        let html = html_table(&df);
        assert!(
            html.contains("<th>object<br>")
                && html.contains("<td>a&lt;b</td>")
                && html.contains("<td>0.2500</td>")
        );
        let long = df!("i" => (0..50u32).collect::<Vec<_>>()).unwrap();
        let html = html_table(&long);
        assert!(html.contains("<td>0</td>") && html.contains("<td>49</td>") && !html.contains("<td>25</td>"));
        assert!(html.contains("shape: (50, 1)") && html.contains("&hellip;"));
    }

    #[test]
    fn pooled_rates_group_the_trials_and_pool_over_objects() {
        let df = df!(
            "object" => ["a", "a", "b", "b", "a", "b"],
            "method" => ["o1", "o1", "o1", "o1", "b1", "b1"],
            "clean_success" => [true, true, true, false, false, false]
        )
        .unwrap();
        let rates = pooled_rates(&df, &["method"], "object", "clean_success").unwrap();
        assert_eq!(crate::io::table::strs(&rates, "method", "t").unwrap(), ["o1", "b1"]);
        assert_eq!(crate::io::table::f64s(&rates, "rate", "t").unwrap(), [0.75, 0.0]);
        let pooled = Rate::pooled(&[(2, 2), (1, 2)], 0);
        assert_eq!(crate::io::table::f64s(&rates, "lo", "t").unwrap()[0], pooled.lo);
        assert!(
            pooled_rates(&df, &["cameras"], "object", "clean_success")
                .unwrap_err()
                .to_string()
                .contains("cameras")
        );
        assert!(pooled_rates(&df, &["method"], "object", "method").is_err());
        let counts = df!("n" => [3i64, 4], "s" => ["a", "b"]).unwrap();
        assert_eq!(numbers(&counts, "n").unwrap(), [3.0, 4.0]);
        assert!(numbers(&counts, "s").unwrap_err().to_string().contains("not numbers"));
        let b1 = rows_where(&df, "method", "b1").unwrap();
        assert_eq!(b1.height(), 2);
        assert!(rows_where(&df, "cameras", "x").unwrap_err().to_string().contains("cameras"));
    }

    #[test]
    fn plots_draw_their_series_and_refuse_what_they_cannot_draw() {
        let svg = line_plot(
            "loss",
            "epoch",
            "L1",
            &[("train", vec![(0.0, 1.0), (1.0, 0.5)]), ("val", vec![(0.0, 1.2)])],
            true,
        )
        .unwrap();
        assert!(
            svg.starts_with("<svg")
                && svg.contains("train")
                && svg.contains("val")
                && svg.contains("<polyline")
        );
        assert!(
            line_plot("x", "a", "b", &[("s", vec![(0.0, f64::NAN)])], false)
                .unwrap_err()
                .to_string()
                .contains("finite")
        );
        assert!(
            line_plot("x", "a", "b", &[("s", vec![(0.0, 0.0)])], true)
                .unwrap_err()
                .to_string()
                .contains("above 0")
        );
        let svg =
            rates_plot("success", "clean", &[("O1", Rate::new(9, 10)), ("NGDF", Rate::new(1, 10))]).unwrap();
        assert!(svg.contains("O1") && svg.contains("0.90 (n=10)") && svg.contains("0.10 (n=10)"));
        assert!(rates_plot("none", "y", &[]).is_err());
    }
}
