//! ListRuns a page at a time: runs in creation order, as summaries (no rounds), at most
//! [`MAX_PAGE_SIZE`] per page, so that one call's answer and cost stay bounded however many
//! runs the coordinator holds. A page's token is the id of its last run: opaque to clients,
//! valid as long as the run is listed (across restarts too, since runs are restored in
//! creation order), and, once the run is deleted, until the coordinator restarts.

use crate::run::Runs;
use trot_proto::limits::{DEFAULT_PAGE_SIZE, MAX_PAGE_SIZE};
use trot_proto::{ListRunsRequest, ListRunsResponse};

/// A ListRuns request refused, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PageError {
    #[error("page_size = {0}: must be in 0..={MAX_PAGE_SIZE} (0 means {DEFAULT_PAGE_SIZE})")]
    Size(u32),
    #[error(
        "page_token '{0}': not a next_page_token of this coordinator (pass the last page's, or \
         none for the first page)"
    )]
    Token(String),
}

/// The page of runs `request` asks for.
pub fn page(runs: &Runs, request: &ListRunsRequest) -> Result<ListRunsResponse, PageError> {
    let size = match request.page_size {
        0 => DEFAULT_PAGE_SIZE,
        size if size <= MAX_PAGE_SIZE => size,
        size => return Err(PageError::Size(size)),
    };
    let token = &request.page_token;
    let after = (!token.is_empty()).then_some(token.as_str());
    let page = runs
        .page(after, size as usize)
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
