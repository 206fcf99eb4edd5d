//! `trot robot show`: what was loaded from a robot bundle; `trot robot upload|list|delete`: the
//! bundles a coordinator keeps for runs to name by hash (UploadBundle, ListBundles,
//! DeleteBundle).

use super::client::{Client, all_pages, connect};
use crate::cli::RobotCommand;
use crate::views::robot::{RobotView, UploadView, uploads_table};
use crate::views::{KeyOrder, to_json};
use std::path::Path;
use trot_proto as proto;
use trot_proto::limits::MAX_PAGE_SIZE;
use trot_worker::{PackedBundle, RobotBundle};

pub fn show(path: &Path, as_json: bool) -> anyhow::Result<()> {
    let (bundle, model) = super::load_model(path)?;
    let view = RobotView::new(&bundle, &model);
    if as_json {
        super::print(&to_json(&view, KeyOrder::Sorted)?)
    } else {
        super::print(&view.text()?)
    }
}

/// The subcommands that talk to a coordinator.
pub async fn remote(command: &RobotCommand) -> anyhow::Result<()> {
    match command {
        RobotCommand::Show { robot, json } => show(robot, *json),
        RobotCommand::Upload { robot, coordinator } => {
            let packed = PackedBundle::pack(&RobotBundle::load(robot)?)?;
            let uploaded = connect(coordinator)
                .await?
                .upload_bundle(proto::Bundle::from(&packed))
                .await?
                .into_inner();
            super::print(&format!(
                "{}  {} ({} bytes)\n",
                uploaded.hash, uploaded.robot, uploaded.size
            ))
        }
        RobotCommand::List { coordinator, json } => {
            let uploads = list_all(&mut connect(coordinator).await?).await?;
            let views = || uploads.iter().map(UploadView::from).collect::<Vec<_>>();
            super::print_json_or_text(*json, views, || uploads_table(&uploads))
        }
        RobotCommand::Delete { hash, coordinator } => {
            let request = proto::DeleteBundleRequest { hash: hash.clone() };
            let deleted = connect(coordinator)
                .await?
                .delete_bundle(request)
                .await?
                .into_inner();
            super::print(&crate::views::data::deleted(&deleted)?)
        }
    }
}

/// Every uploaded bundle, the oldest first, a page at a time.
async fn list_all(client: &mut Client) -> anyhow::Result<Vec<proto::UploadBundleResponse>> {
    all_pages(async |page_token| {
        let request = proto::ListBundlesRequest {
            page_size: MAX_PAGE_SIZE,
            page_token,
        };
        let page = client.list_bundles(request).await?.into_inner();
        Ok((page.bundles, page.next_page_token))
    })
    .await
}
