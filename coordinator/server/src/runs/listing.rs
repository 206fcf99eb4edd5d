//! ListRuns and ListBundles a page at a time: runs in creation order, as summaries (no
//! rounds), and uploaded bundles in upload order, at most [`MAX_PAGE_SIZE`] per page, so that
//! one call's answer and cost stay bounded however many the coordinator holds. A page's token
//! is the id of its last run (the hash of its last bundle): opaque to clients, valid as long as
//! the run is listed (across restarts too, since runs are restored in creation order), and,
//! once the run is deleted, until the coordinator restarts.

use crate::runs::handle::Runs;
use crate::storage::store::{Store, StoreError};
use trot_proto::limits::{DEFAULT_PAGE_SIZE, MAX_PAGE_SIZE};
use trot_proto::{ListBundlesRequest, ListBundlesResponse, ListRunsRequest, ListRunsResponse};

/// A ListRuns request refused, naming the field.
#[derive(Debug, thiserror::Error)]
pub enum PageError {
    #[error("page_size = {0}: must be in 0..={MAX_PAGE_SIZE} (0 means {DEFAULT_PAGE_SIZE})")]
    Size(u32),
    #[error(
        "page_token '{0}': not a next_page_token of this coordinator (pass the last page's, or \
         none for the first page)"
    )]
    Token(String),
    /// The store could not read the page (ListBundles).
    #[error("the store could not read the page: {0}")]
    Store(#[from] StoreError),
}

/// The page size a request asks for, and the item its token names (none for the first page).
fn asked(page_size: u32, token: &str) -> Result<(usize, Option<&str>), PageError> {
    let size = match page_size {
        0 => DEFAULT_PAGE_SIZE,
        size if size <= MAX_PAGE_SIZE => size,
        size => return Err(PageError::Size(size)),
    };
    Ok((size as usize, (!token.is_empty()).then_some(token)))
}

/// The page of uploaded bundles `request` asks for.
pub fn bundles_page(
    store: &Store,
    request: &ListBundlesRequest,
) -> Result<ListBundlesResponse, PageError> {
    let token = &request.page_token;
    let (size, after) = asked(request.page_size, token)?;
    let page = store
        .uploads_page(after, size)?
        .ok_or_else(|| PageError::Token(shown(token)))?;
    Ok(ListBundlesResponse {
        bundles: page.bundles,
        next_page_token: page.more_after.unwrap_or_default(),
    })
}

/// The page of runs `request` asks for.
pub fn page(runs: &Runs, request: &ListRunsRequest) -> Result<ListRunsResponse, PageError> {
    let token = &request.page_token;
    let (size, after) = asked(request.page_size, token)?;
    let page = runs
        .page(after, size)
        .ok_or_else(|| PageError::Token(shown(token)))?;
    Ok(ListRunsResponse {
        runs: page.items.iter().map(|run| run.summary()).collect(),
        next_page_token: page.more_after.unwrap_or_default(),
    })
}

/// Most characters of a refused token an error message repeats.
const SHOWN_TOKEN_CHARS: usize = 64;

/// `token` as an error names it: cut short if long, so a refusal stays small.
fn shown(token: &str) -> String {
    if token.chars().count() <= SHOWN_TOKEN_CHARS {
        return token.to_string();
    }
    token.chars().take(SHOWN_TOKEN_CHARS).collect::<String>() + "..."
}
