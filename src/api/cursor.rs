//! Pages of lists and their opaque cursors. A list that only grows at its end (episodes, evaluations,
//! environments, presets) is paged by position; a list items leave (agents, sweeps) is paged by the
//! last item returned, so deleting an item while a client pages skips nothing and repeats nothing.
//! Cursors are URL-safe base64 that clients pass back unread.

use axum::Json;
use base64::Engine;
use base64::engine::general_purpose::URL_SAFE_NO_PAD as BASE64;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use super::errors::ApiError;
use super::extract::count;

/// `limit` and `cursor` of every list route.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct PageParams {
    pub(super) limit: Option<usize>,
    pub(super) cursor: Option<String>,
}

/// Where the next page starts.
#[derive(Debug, Clone, PartialEq)]
enum Cursor {
    /// At this position of a list that only grows.
    At(usize),
    /// After the item created at this time (Unix seconds) with this id.
    After(f64, String),
}

impl Cursor {
    fn encode(&self) -> String {
        let text = match self {
            Cursor::At(n) => format!("@{n}"),
            Cursor::After(created, id) => format!("{created}/{id}"),
        };
        BASE64.encode(text)
    }

    fn decode(cursor: &str) -> Option<Cursor> {
        let text = String::from_utf8(BASE64.decode(cursor).ok()?).ok()?;
        if let Some(n) = text.strip_prefix('@') {
            return n.parse().ok().map(Cursor::At);
        }
        let (created, id) = text.split_once('/')?;
        let created: f64 = created.parse().ok()?;
        created
            .is_finite()
            .then(|| Cursor::After(created, id.to_string()))
    }
}

fn invalid(cursor: &str) -> ApiError {
    ApiError::invalid(format!(
        "invalid cursor {cursor:?}; pass back a next_cursor unchanged"
    ))
}

/// Where the page `params` asks for starts: 0 without a cursor, else what `locate` makes of a valid
/// one (`None`: a cursor of the other kind of list).
fn start(
    params: &PageParams,
    locate: impl FnOnce(Cursor) -> Option<usize>,
) -> Result<usize, ApiError> {
    match &params.cursor {
        None => Ok(0),
        Some(c) => Cursor::decode(c).and_then(locate).ok_or_else(|| invalid(c)),
    }
}

/// The page of at most `params.limit` items from `start`, with the cursor `after(end)` when more
/// follow.
fn page_from<T: Serialize>(
    items: &[T],
    start: usize,
    params: &PageParams,
    after: impl FnOnce(usize) -> Cursor,
) -> Result<Json<Value>, ApiError> {
    let limit = count("limit", params.limit.unwrap_or(100) as u64)?;
    let end = (start + limit).min(items.len());
    let next = (end < items.len() && end > start).then(|| after(end));
    Ok(Json(
        json!({"items": &items[start..end], "next_cursor": next.map(|c| c.encode())}),
    ))
}

/// One page of a list that only grows at its end: `{"items": […], "next_cursor": "…" | null}`.
pub(super) fn page<T: Serialize>(
    items: &[T],
    params: &PageParams,
) -> Result<Json<Value>, ApiError> {
    let start = start(params, |c| match c {
        Cursor::At(n) => Some(n.min(items.len())),
        Cursor::After(..) => None,
    })?;
    page_from(items, start, params, Cursor::At)
}

/// One page of a list items may leave, in creation order; `keys` gives each item's creation time
/// (Unix seconds) and id. The next page starts after the last item returned, or, if that item has
/// gone since, after every item created no later than it.
pub(super) fn keyed_page<T: Serialize>(
    items: &[T],
    keys: &[(f64, &str)],
    params: &PageParams,
) -> Result<Json<Value>, ApiError> {
    let start = start(params, |c| match c {
        Cursor::After(created, id) => Some(match keys.iter().position(|k| k.1 == id) {
            Some(i) => i + 1,
            None => keys
                .iter()
                .position(|k| k.0 > created)
                .unwrap_or(items.len()),
        }),
        Cursor::At(_) => None,
    })?;
    page_from(items, start, params, |end| {
        Cursor::After(keys[end - 1].0, keys[end - 1].1.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cursors_read_back_and_reject_anything_else() {
        for c in [
            Cursor::At(0),
            Cursor::At(17),
            Cursor::After(1.765e9, "ab12".into()),
        ] {
            assert_eq!(Cursor::decode(&c.encode()), Some(c));
        }
        for bad in [
            "",
            "2",
            "abc",
            "@x",
            "!!",
            &BASE64.encode("nan/x"),
            &BASE64.encode("@-1"),
        ] {
            assert_eq!(Cursor::decode(bad), None, "{bad}");
        }
    }

    #[test]
    fn a_keyed_page_skips_nothing_when_the_last_item_returned_is_deleted() {
        let all = ["a", "b", "c", "d"];
        let keys: Vec<(f64, &str)> = all
            .iter()
            .enumerate()
            .map(|(i, id)| (i as f64, *id))
            .collect();
        let params = |cursor: Option<String>| PageParams {
            limit: Some(2),
            cursor,
        };
        let first = keyed_page(&all, &keys, &params(None)).unwrap().0;
        assert_eq!(first["items"], json!(["a", "b"]));
        let cursor = first["next_cursor"].as_str().unwrap().to_string();
        // "b" is deleted before the next page is asked for.
        let rest = ["a", "c", "d"];
        let rest_keys = vec![keys[0], keys[2], keys[3]];
        let second = keyed_page(&rest, &rest_keys, &params(Some(cursor)))
            .unwrap()
            .0;
        assert_eq!(second["items"], json!(["c", "d"]));
        assert_eq!(second["next_cursor"], Value::Null);
    }
}
