//! Writing a complete `.rrd` file from the stream a recording wrote: the messages are read
//! back, the chunks of each entity are merged (so chunk boundaries do not depend on when the
//! recorder happened to flush), and chunk and row identifiers are renumbered from fixed bases in
//! their original order (so identical runs give identical bytes; the order of rows, which
//! decides which static value is the latest, is kept). The file ends with Rerun's footer.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::Path;

use rerun::external::re_log_encoding::{
    CrateVersion, DecoderApp, Encoder, EncodingOptions, StreamFooter,
};
use rerun::external::re_log_types::{SetStoreInfo, StoreId, StoreKind};
use rerun::external::re_tuid::Tuid;
use rerun::log::{Chunk, ChunkId, LogMsg, RowId};

use crate::error::{ConfigError, Error, FileError};

/// Upper 64 bits (the "time" of a TUID) of the renumbered identifiers.
const INFO_BASE: u128 = 1 << 64;
const CHUNK_BASE: u128 = 2 << 64;
const ROW_BASE: u128 = 3 << 64;

/// A store's place in the file: the recording before its layout, then by id.
type StoreKey = (u8, String);

/// Chunks to merge, by store and group.
type Groups = BTreeMap<(StoreKey, String), (StoreId, Vec<Chunk>)>;

fn store_key(s: &StoreId) -> StoreKey {
    (
        u8::from(s.kind() != StoreKind::Recording),
        s.recording_id().to_string(),
    )
}

/// Rewrites the stream in `input` into `out`; returns the number of messages read. With
/// `tolerant`, a stream cut short (a killed run) is read up to the cut; otherwise an
/// undecodable message is an error.
///
/// The file's order is canonical, whatever order the recorder's threads interleaved the
/// stream in: each store (the recording, then its layout) with its announcement and its chunks
/// by entity; rows are numbered by their order within their entity, which is the order they
/// were logged in (one thread logs an entity), and which decides what a static value is.
pub fn rewrite(input: &Path, out: File, path: &Path, tolerant: bool) -> Result<usize, Error> {
    let reader = File::open(input)
        .map_err(|e| ConfigError::new(format!("cannot read {}: {e}", input.display())))?;
    let failed = |e: &dyn std::fmt::Display| {
        FileError::new("write", path, std::io::Error::other(e.to_string()))
    };
    let mut infos: BTreeMap<StoreKey, SetStoreInfo> = BTreeMap::new();
    let mut groups: Groups = BTreeMap::new();
    let mut activations: BTreeMap<StoreKey, LogMsg> = BTreeMap::new();
    let mut read = 0;
    for msg in DecoderApp::decode_lazy(BufReader::new(reader)) {
        let msg: LogMsg = match msg {
            Ok(m) => m,
            Err(_) if tolerant => break,
            Err(e) => return Err(failed(&format!("the stream does not decode: {e}")).into()),
        };
        read += 1;
        match msg {
            // A store announced again (a layout sent twice) keeps its first announcement.
            LogMsg::SetStoreInfo(info) => {
                infos.entry(store_key(&info.info.store_id)).or_insert(info);
            }
            LogMsg::ArrowMsg(store, m) => {
                let chunk = Chunk::from_arrow_msg(&m).map_err(|e| failed(&e))?;
                groups
                    .entry((store_key(&store), group_key(&chunk)))
                    .or_insert_with(|| (store.clone(), Vec::new()))
                    .1
                    .push(chunk);
            }
            LogMsg::BlueprintActivationCommand(c) => {
                let key = store_key(&c.blueprint_id);
                activations.insert(key, LogMsg::BlueprintActivationCommand(c));
            }
        }
    }
    let merged: Vec<(StoreId, Chunk)> = groups
        .into_values()
        .map(|(store, chunks)| merge(chunks).map(|c| (store, c)))
        .collect::<Result<_, _>>()
        .map_err(|e| failed(&e))?;
    let (ranks, entity_index) = row_ranks(&merged);

    let mut enc = Encoder::new_eager(
        CrateVersion::LOCAL,
        EncodingOptions::PROTOBUF_COMPRESSED,
        Vec::new(),
    )
    .map_err(|e| failed(&e))?;
    let mut chunk_no = 0u128;
    for (k, (key, mut info)) in infos.into_iter().enumerate() {
        info.row_id = Tuid::from_u128(INFO_BASE + k as u128);
        enc.append(&LogMsg::SetStoreInfo(info))
            .map_err(|e| failed(&e))?;
        for (store, c) in merged.iter().filter(|(s, _)| store_key(s) == key) {
            let entity = (key.clone(), c.entity_path().to_string());
            let (ids, e) = (&ranks[&entity], entity_index[&entity]);
            let rows: Vec<RowId> = c
                .row_ids_slice()
                .iter()
                .map(|r| {
                    let rank = ids.binary_search(&r.as_u128()).unwrap_or(0) as u128;
                    RowId::from_u128(ROW_BASE + (e << 32) + rank)
                })
                .collect();
            let renumbered = Chunk::from_native_row_ids(
                ChunkId::from_u128(CHUNK_BASE + chunk_no),
                c.entity_path().clone(),
                None,
                &rows,
                c.timelines().clone(),
                c.components().clone(),
            )
            .map_err(|e| failed(&e))?;
            chunk_no += 1;
            let msg = renumbered.to_arrow_msg().map_err(|e| failed(&e))?;
            enc.append(&LogMsg::ArrowMsg(store.clone(), msg))
                .map_err(|e| failed(&e))?;
        }
    }
    for msg in activations.into_values() {
        enc.append(&msg).map_err(|e| failed(&e))?;
    }
    enc.finish().map_err(|e| failed(&e))?;
    let mut bytes = enc.into_inner().map_err(|e| failed(&e))?;
    order_footer(&mut bytes).map_err(|e| FileError::new("write", path, e))?;
    let mut w = BufWriter::new(out);
    w.write_all(&bytes)
        .and_then(|_| w.flush())
        .map_err(|e| FileError::new("write", path, e))?;
    Ok(read)
}

/// Each entity's row ids, sorted (a row's rank within its entity is its new number), and
/// each entity's number (in the order of the keys: store, then entity path).
type Ranks = BTreeMap<(StoreKey, String), Vec<u128>>;

fn row_ranks(merged: &[(StoreId, Chunk)]) -> (Ranks, BTreeMap<(StoreKey, String), u128>) {
    let mut ranks: Ranks = BTreeMap::new();
    for (store, c) in merged {
        ranks
            .entry((store_key(store), c.entity_path().to_string()))
            .or_default()
            .extend(c.row_ids_slice().iter().map(|r| r.as_u128()));
    }
    let entity_index = ranks.keys().cloned().zip(0u128..).collect();
    for ids in ranks.values_mut() {
        ids.sort_unstable();
    }
    (ranks, entity_index)
}

/// Puts the file's footer in a fixed order: its manifests (one per store: the recording and its
/// layout) and the fields of each manifest's schema. The encoder builds both from hash maps, so
/// their order — and the file's bytes — would change from run to run; readers find manifests
/// by store and columns by name.
fn order_footer(bytes: &mut Vec<u8>) -> std::io::Result<()> {
    use re_protos::common::v1alpha1::Schema;
    use re_protos::external::prost::Message as _;
    use re_protos::log_msg::v1alpha1::RrdFooter;
    use rerun::external::arrow::datatypes::Schema as ArrowSchema;
    let bad = |what: String| std::io::Error::new(std::io::ErrorKind::InvalidData, what);
    let n = bytes.len();
    let tail = n
        .checked_sub(StreamFooter::ENCODED_SIZE_BYTES)
        .ok_or_else(|| bad("no stream footer".into()))?;
    let word = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    let (start, len) = (word(bytes, tail) as usize, word(bytes, tail + 8) as usize);
    // The footer message: a 16-byte header (kind, length), then the footer itself.
    let header = start
        .checked_sub(16)
        .ok_or_else(|| bad("bad footer span".into()))?;
    if start + len > tail {
        return Err(bad("bad footer span".into()));
    }
    let mut footer =
        RrdFooter::decode(&bytes[start..start + len]).map_err(|e| bad(e.to_string()))?;
    for m in &mut footer.manifests {
        if let Some(schema) = &m.sorbet_schema {
            let arrow = ArrowSchema::try_from(schema).map_err(|e| bad(e.to_string()))?;
            let mut fields: Vec<_> = arrow.fields().iter().cloned().collect();
            fields.sort_by(|a, b| a.name().cmp(b.name()));
            let sorted = ArrowSchema::new_with_metadata(fields, arrow.metadata().clone());
            m.sorbet_schema = Some(Schema::try_from(&sorted).map_err(|e| bad(e.to_string()))?);
        }
    }
    footer.manifests.sort_by_cached_key(|m| m.encode_to_vec());
    let ordered = footer.encode_to_vec();
    // Reassemble the end: the footer message's header with the new length, the footer, and the
    // stream footer pointing at it (offset, length, checksum).
    let kind = bytes[header..header + 8].to_vec();
    let mut stream_footer = bytes[tail..].to_vec();
    bytes.truncate(header);
    bytes.extend_from_slice(&kind);
    bytes.extend_from_slice(&(ordered.len() as u64).to_le_bytes());
    let at = bytes.len() as u64;
    bytes.extend_from_slice(&ordered);
    stream_footer[..8].copy_from_slice(&at.to_le_bytes());
    stream_footer[8..16].copy_from_slice(&(ordered.len() as u64).to_le_bytes());
    stream_footer[16..20].copy_from_slice(&StreamFooter::compute_crc(&ordered).to_le_bytes());
    bytes.extend_from_slice(&stream_footer);
    Ok(())
}

/// Chunks that can be merged share an entity, being static or not, their timelines and their
/// components.
fn group_key(c: &Chunk) -> String {
    let mut timelines: Vec<String> = c.timelines().keys().map(|t| t.to_string()).collect();
    timelines.sort();
    let mut components: Vec<String> = c.components().0.keys().map(|k| k.to_string()).collect();
    components.sort();
    format!(
        "{}|{}|{}|{}",
        c.entity_path(),
        c.is_static(),
        timelines.join(","),
        components.join(",")
    )
}

/// Merges chunks pairwise, neighbours first (so each row is copied O(log n) times).
fn merge(mut chunks: Vec<Chunk>) -> rerun::log::ChunkResult<Chunk> {
    while chunks.len() > 1 {
        let mut next = Vec::with_capacity(chunks.len().div_ceil(2));
        let mut it = chunks.into_iter();
        while let Some(a) = it.next() {
            match it.next() {
                Some(b) => next.push(Chunk::concat_and_sort(&a, &b)?),
                None => next.push(a),
            }
        }
        chunks = next;
    }
    Ok(chunks.pop().expect("a group has a chunk"))
}
