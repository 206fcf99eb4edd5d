//! `trot bench metrics`: what Prometheus metrics cost, on real processes started by the cluster
//! harness, printed beside the targets.
//!
//! - scrape: a coordinator (with its HTTP port) serving `--workers` workers of one slot and
//!   `--runs` unfinished runs, each past its initial round (so every per-run series is there);
//!   `--scrapes` GETs of `/metrics`, each a new loopback connection, as Prometheus makes them.
//!   The figures are the median and slowest time and the size of the answer.
//! - round overhead: `trot bench cluster`'s overhead measurement (16,000 evaluations of 0.01 s
//!   episodes, 32 candidates a round, 4 workers x 8 slots), on a coordinator whose `/metrics`
//!   nobody reads and on one scraped 10 times a second (40 to 1500 times Prometheus' usual
//!   rate), `--trials` times each, interleaved; with `--binary`, also on another build's
//!   coordinator (such as one from before the metrics). Medians, and their ratios to the
//!   unscraped coordinator's.

use super::cluster::{Overhead, round_overhead, verdict};
use super::sim::median as median_of;
use crate::cli::{BenchMetricsArgs, CoordinatorUrl, EpisodeArgs, RobotArg, TrialArgs};
use crate::commands::client::{self, connect};
use crate::exit::InvalidInput;
use anyhow::Context;
use std::fmt::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use trot_harness::{Cluster, CoordinatorConfig, WorkerConfig};

/// A scrape of 100 runs and 32 workers should take at most this long (Prometheus' default
/// scrape timeout is 10 s; a scrape should be a tiny part of it).
const SCRAPE_TARGET: Duration = Duration::from_millis(50);
/// Scraping at 10 Hz should cost a round at most this ratio of the unscraped overhead.
const OVERHEAD_RATIO_TARGET: f64 = 1.1;
/// How often the scraped coordinator's `/metrics` is read during the overhead measurement.
const SCRAPE_PERIOD: Duration = Duration::from_millis(100);
/// How long the runs may take to pass their initial rounds.
const SETTLING: Duration = Duration::from_secs(120);

pub async fn run(args: &BenchMetricsArgs) -> anyhow::Result<()> {
    if args.runs == 0 || args.workers == 0 || args.scrapes == 0 || args.trials == 0 {
        return Err(InvalidInput(
            "--runs, --workers, --scrapes and --trials: each at least 1".into(),
        )
        .into());
    }
    let this = std::env::current_exe().context("locating the trot binary")?;
    let mut out = String::new();
    scrape_figures(args, &this, &mut out).await?;
    overhead_figures(args, &this, &mut out).await?;
    crate::commands::print(&out)
}

async fn scrape_figures(
    args: &BenchMetricsArgs,
    binary: &Path,
    out: &mut String,
) -> anyhow::Result<()> {
    let mut cluster = Cluster::start(CoordinatorConfig::new(binary).http()).await?;
    for i in 0..args.workers {
        cluster.add_worker(&WorkerConfig::new(format!("bench-{i}"), 1))?;
    }
    let http = cluster.http_address().context("the HTTP port")?;
    let mut client = connect(&CoordinatorUrl::local(cluster.url())).await?;
    // Runs that go on for as long as the bench: many rounds of short episodes.
    let spec = super::cluster::spec(
        &RobotArg {
            robot: trot_worker::bundle::BUILTIN_NAME.into(),
        },
        1_000_000,
        2,
        1,
        EpisodeArgs {
            duration: 0.01,
            settle: 0.0,
            step_hz: 240.0,
        },
    );
    for seed in 0..args.runs {
        let spec = crate::cli::RunSpecArgs {
            seed: seed as u64,
            ..spec.clone()
        };
        client
            .create_run(client::create_request(&spec, &TrialArgs::default())?)
            .await?;
    }
    let started = Instant::now();
    let settled = loop {
        let (body, _) = scrape(http).await?;
        let best = body.matches("trot_run_best_fitness_meters{").count();
        let workers = series_value(&body, "trot_workers_connected");
        if best == args.runs && workers == Some(args.workers as f64) {
            break body;
        }
        anyhow::ensure!(
            started.elapsed() < SETTLING,
            "after {SETTLING:?}, {best} of {} runs are past their initial round and \
             {workers:?} of {} workers connected",
            args.runs,
            args.workers
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    let mut times = Vec::with_capacity(args.scrapes);
    let mut sizes = Vec::with_capacity(args.scrapes);
    for _ in 0..args.scrapes {
        let (body, took) = scrape(http).await?;
        times.push(took.as_secs_f64());
        sizes.push(body.len());
    }
    cluster.stop().await?;
    times.sort_by(f64::total_cmp);
    sizes.sort_unstable();
    let median = times[times.len() / 2];
    let slowest = times[times.len() - 1];
    let lines = settled.lines().filter(|l| !l.starts_with('#')).count();
    writeln!(
        out,
        "scrape: /metrics of a coordinator with {} unfinished runs and {} workers, {} scrapes",
        args.runs, args.workers, args.scrapes
    )?;
    writeln!(
        out,
        "  time                median {:.2} ms, slowest {:.2} ms (a new connection each)   target <= {} ms: {}",
        median * 1e3,
        slowest * 1e3,
        SCRAPE_TARGET.as_millis(),
        verdict(median <= SCRAPE_TARGET.as_secs_f64())
    )?;
    writeln!(
        out,
        "  size                {:.1} KiB ({lines} samples)",
        sizes[sizes.len() / 2] as f64 / 1024.0
    )?;
    Ok(())
}

/// One coordinator build under test for the round overhead.
struct Variant {
    name: String,
    binary: PathBuf,
    /// Serve the HTTP port and read `/metrics` every [`SCRAPE_PERIOD`] meanwhile.
    scraped: bool,
    medians: Vec<f64>,
    rates: Vec<f64>,
}

async fn overhead_figures(
    args: &BenchMetricsArgs,
    this: &Path,
    out: &mut String,
) -> anyhow::Result<()> {
    let variant = |name: &str, binary: &Path, scraped| Variant {
        name: name.into(),
        binary: binary.to_path_buf(),
        scraped,
        medians: Vec::new(),
        rates: Vec::new(),
    };
    let mut variants = vec![
        variant("this build, /metrics not read", this, false),
        variant("this build, /metrics read at 10 Hz", this, true),
    ];
    if let Some(old) = &args.binary {
        variants.push(variant(&format!("{}", old.display()), old, false));
    }
    for _ in 0..args.trials {
        for variant in &mut variants {
            let Overhead { rate, median, .. } = measure(variant).await?;
            variant.medians.push(median);
            variant.rates.push(rate);
        }
    }
    writeln!(
        out,
        "round overhead with metrics: trot bench cluster's overhead run (16,000 evaluations of \
         0.01 s episodes, 32 candidates per round, 4 workers x 8 slots), {} trials each, medians",
        args.trials
    )?;
    let base = median_of(&variants[0].medians);
    for variant in &variants {
        let median = median_of(&variant.medians);
        writeln!(
            out,
            "  {:<40} {:.3} ms per round ({:.2}x), {:.0} evaluations/s",
            variant.name,
            median * 1e3,
            median / base,
            median_of(&variant.rates)
        )?;
    }
    let scraped = median_of(&variants[1].medians) / base;
    writeln!(
        out,
        "  scraped at 10 Hz / not read: {scraped:.2}x   target <= {OVERHEAD_RATIO_TARGET}x: {}",
        verdict(scraped <= OVERHEAD_RATIO_TARGET)
    )?;
    Ok(())
}

/// Measures the round overhead of `variant` on a fresh cluster of 4 workers x 8 slots.
async fn measure(variant: &Variant) -> anyhow::Result<Overhead> {
    let mut config = CoordinatorConfig::new(&variant.binary);
    if variant.scraped {
        config = config.http();
    }
    let mut cluster = Cluster::start(config).await?;
    for i in 0..4 {
        cluster.add_worker(&WorkerConfig::new(format!("overhead-{i}"), 8))?;
    }
    let scraper = cluster.http_address().map(|http| {
        tokio::spawn(async move {
            let mut tick = tokio::time::interval(SCRAPE_PERIOD);
            loop {
                tick.tick().await;
                if let Err(error) = scrape(http).await {
                    eprintln!("warning: scraping /metrics: {error:#}");
                }
            }
        })
    });
    let measured = round_overhead(cluster.url()).await;
    if let Some(scraper) = scraper {
        scraper.abort();
    }
    cluster.stop().await?;
    measured
}

/// GETs `/metrics` from `address` on a new connection; returns the body and the time taken.
async fn scrape(address: SocketAddr) -> anyhow::Result<(String, Duration)> {
    let started = Instant::now();
    let mut stream = tokio::net::TcpStream::connect(address).await?;
    let request = format!("GET /metrics HTTP/1.1\r\nHost: {address}\r\nConnection: close\r\n\r\n");
    stream.write_all(request.as_bytes()).await?;
    let mut response = Vec::new();
    stream.read_to_end(&mut response).await?;
    let took = started.elapsed();
    let response = String::from_utf8(response).context("a /metrics answer in UTF-8")?;
    let (head, body) = response
        .split_once("\r\n\r\n")
        .context("an HTTP answer with a body")?;
    anyhow::ensure!(head.starts_with("HTTP/1.1 200"), "/metrics answered {head}");
    Ok((body.to_string(), took))
}

/// The value of the unlabelled series `name` in an OpenMetrics text.
fn series_value(text: &str, name: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
}
