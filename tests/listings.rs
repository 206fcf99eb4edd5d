//! Listings and watches whose size a client cannot blow up, tried against a real coordinator
//! and real workers: ListRuns answers pages of summaries (every run exactly once across the
//! pages, no rounds in them) and refuses a bad page size or token naming it; WatchRun sends the
//! run whole once, then only what changed, each round once; and `trot run watch`, which builds
//! the run from those updates, shows it as `trot run get` does.

use crate::support::{
    Cluster, PATIENCE, assert_invalid_argument, grpc_client as client, runtime, within,
};
use prost::Message;
use trot_proto::limits::{DEFAULT_PAGE_SIZE, MAX_PAGE_SIZE};
use trot_proto::{self as proto, RunState};

/// A CreateRun request of the built-in robot: `evaluations` candidates in rounds of one, of
/// 0.5 s episodes.
fn create_request(evaluations: u64) -> proto::CreateRunRequest {
    let robot = trot_worker::RobotBundle::builtin().expect("the built-in robot");
    let packed = trot_worker::PackedBundle::pack(&robot).expect("the built-in robot packs");
    proto::CreateRunRequest {
        spec: Some(proto::RunSpec {
            robot: "trotbot".into(),
            evaluations,
            candidates: 1,
            seed: Some(3),
            mutation_scale: 0.1,
            mutation_rule: proto::MutationRule::Paper as i32,
            settings: Some(
                trot_worker::EpisodeSettings {
                    duration: 0.5,
                    ..Default::default()
                }
                .into(),
            ),
            ..Default::default()
        }),
        bundle: Some(proto::Bundle::from(&packed)),
        robot: None,
    }
}

fn list(page_size: u32, page_token: &str) -> proto::ListRunsRequest {
    proto::ListRunsRequest {
        page_size,
        page_token: page_token.into(),
    }
}

#[test]
fn pages_list_every_run_exactly_once_in_creation_order_without_rounds() {
    let mut cluster = Cluster::start(0);
    let (created, listed, whole) = runtime().block_on(async {
        let mut client = client(&cluster.url).await;
        let mut created = Vec::new();
        for _ in 0..7 {
            let run = client.create_run(create_request(2)).await.unwrap();
            created.push(run.into_inner().id);
        }
        // The first run ends, so that it has rounds to leave out of the listing.
        cluster.add_worker();
        let first = cluster.wait_for_end(&created[0], PATIENCE);
        assert_eq!(first["state"], "succeeded", "{first}");
        let mut listed = Vec::new();
        let mut token = String::new();
        loop {
            let page = client
                .list_runs(list(3, &token))
                .await
                .unwrap()
                .into_inner();
            assert!(
                page.runs.len() <= 3,
                "{} runs in a page of 3",
                page.runs.len()
            );
            listed.extend(page.runs);
            if page.next_page_token.is_empty() {
                break;
            }
            token = page.next_page_token;
        }
        let request = proto::GetRunRequest {
            id: created[0].clone(),
        };
        let whole = client.get_run(request).await.unwrap().into_inner();
        (created, listed, whole)
    });
    let ids: Vec<&str> = listed.iter().map(|r| r.id.as_str()).collect();
    assert_eq!(ids, created, "not every run once, in creation order");
    for run in &listed {
        assert!(run.rounds.is_empty(), "run {} listed with rounds", run.id);
    }
    // The listing leaves out the rounds only: the rest is the run as GetRun gives it.
    assert_eq!(whole.rounds.len(), 3, "{:?}", whole.rounds);
    let first = &listed[0];
    assert_eq!((first.state(), first.round), (RunState::Succeeded, 2));
    assert_eq!(
        proto::Run {
            rounds: Vec::new(),
            ..whole
        },
        *first
    );
    // The command line pages through the same listing.
    let cli = crate::support::json_of(&cluster.client(&["run", "list", "--json"]));
    let cli_ids: Vec<&str> = cli
        .as_array()
        .expect("a list")
        .iter()
        .map(|r| r["id"].as_str().expect("an id"))
        .collect();
    assert_eq!(cli_ids, created);
    assert!(cli[0].get("rounds").is_none(), "{}", cli[0]);
}

#[test]
fn a_bad_page_size_or_page_token_is_refused_naming_it_and_0_means_the_default() {
    let cluster = Cluster::start(0);
    runtime().block_on(async {
        let mut client = client(&cluster.url).await;
        // One run more than a default page holds (no worker: they stay queued).
        let runs = DEFAULT_PAGE_SIZE as usize + 1;
        for _ in 0..runs {
            client.create_run(create_request(2)).await.unwrap();
        }
        let refused = |status: tonic::Status, needles: &[&str]| {
            assert_invalid_argument(&status, needles);
        };
        let too_large = client.list_runs(list(MAX_PAGE_SIZE + 1, "")).await;
        let size = format!("page_size = {}", MAX_PAGE_SIZE + 1);
        refused(
            too_large.expect_err("too large a page"),
            &[&size, &format!("0..={MAX_PAGE_SIZE}")],
        );
        let bogus = client.list_runs(list(0, "not-a-token")).await;
        refused(
            bogus.expect_err("a made-up token"),
            &["page_token 'not-a-token'"],
        );
        // A huge token is named, but not repeated whole.
        let huge = "t".repeat(100_000);
        let status = client
            .list_runs(list(0, &huge))
            .await
            .expect_err("a made-up token");
        refused(status.clone(), &["page_token 'tttt"]);
        assert!(status.message().len() < 1000, "{}", status.message().len());
        // Page size 0 is the default; the largest page is taken.
        let page = client.list_runs(list(0, "")).await.unwrap().into_inner();
        assert_eq!(page.runs.len(), DEFAULT_PAGE_SIZE as usize);
        assert!(!page.next_page_token.is_empty());
        let page = client.list_runs(list(MAX_PAGE_SIZE, "")).await;
        let page = page.unwrap().into_inner();
        assert_eq!(page.runs.len(), runs);
        assert!(page.next_page_token.is_empty());
    });
}

#[test]
fn a_watch_sends_the_run_whole_then_each_round_once_and_nothing_unchanged() {
    const EVALUATIONS: u64 = 12;
    let mut cluster = Cluster::start(0);
    let (updates, whole) = runtime().block_on(async {
        let mut client = client(&cluster.url).await;
        let id = client
            .create_run(create_request(EVALUATIONS))
            .await
            .unwrap()
            .into_inner()
            .id;
        let request = proto::GetRunRequest { id: id.clone() };
        let mut stream = client
            .watch_run(request.clone())
            .await
            .unwrap()
            .into_inner();
        let mut updates: Vec<proto::RunUpdate> = Vec::new();
        // No worker yet: the run says it waits, and then keeps waiting, which is no change.
        loop {
            let next = within("the watch's next update", PATIENCE, stream.message()).await;
            let update = next.unwrap().expect("an update");
            let waiting = update.run.as_ref().is_some_and(|r| r.waiting_for_workers);
            updates.push(update);
            if waiting {
                break;
            }
        }
        cluster.add_worker();
        let what = "the watch's next update or its end";
        while let Some(update) = within(what, PATIENCE, stream.message()).await.unwrap() {
            updates.push(update);
        }
        (updates, client.get_run(request).await.unwrap().into_inner())
    });
    assert_eq!(whole.state(), RunState::Succeeded, "{}", whole.error);
    assert_eq!(whole.rounds.len() as u64, EVALUATIONS + 1);

    // Each round once, in order, and together exactly the run's rounds.
    let sent: Vec<proto::RoundRecord> = updates.iter().flat_map(|u| u.rounds.clone()).collect();
    assert_eq!(sent, whole.rounds);
    // Every message shows a change: new rounds, or a summary unlike the one before.
    for pair in updates.windows(2) {
        assert!(
            !pair[1].rounds.is_empty() || pair[1].run != pair[0].run,
            "a message without any change: {:?}",
            pair[1].run
        );
    }
    let last = updates.last().expect("updates").run.clone().unwrap();
    assert_eq!(
        last,
        proto::Run {
            rounds: Vec::new(),
            ..whole.clone()
        }
    );
    // So the stream's bytes grow with the rounds, not with their square: at most the whole
    // run once, plus a summary per message.
    let bytes: usize = updates.iter().map(Message::encoded_len).sum();
    let summary = last.encoded_len() + 16;
    let bound = whole.encoded_len() + updates.len() * summary;
    assert!(
        bytes <= bound,
        "{bytes} bytes in {} messages; at most {bound}",
        updates.len()
    );
}

#[test]
fn run_watch_shows_the_run_it_built_from_updates_as_run_get_does() {
    let cluster = Cluster::start(1);
    let id = cluster.create_run("--evaluations 6 --candidates 2 --duration 0.5");
    let watched = cluster.client(&["run", "watch", &id]);
    assert!(
        watched.status.success(),
        "{}",
        String::from_utf8_lossy(&watched.stderr)
    );
    let shown = String::from_utf8(watched.stdout).unwrap();
    assert!(shown.contains("state         succeeded"), "{shown}");
    assert!(shown.contains("last round"), "{shown}");
    let got = cluster.client(&["run", "get", &id]);
    assert_eq!(shown, String::from_utf8(got.stdout).unwrap());
}
