//! One log-time ordered, lazy stream of raw messages across every channel and block of a file.
//!
//! Owns ordering and seeking: blocks are loaded only when the next message could come from
//! them (a block is needed once its earliest log time is not after the earliest pending
//! message), so memory holds a few blocks, not the file. Blocks that will be needed next are
//! decompressed in parallel (rayon) ahead of time. Ties in log time keep file order. Damage in
//! a block is reported in the stream where the block would have been, and the stream goes on.
//! [`MessageStream::map_ahead`] moves per-message work (decoding) into that parallel read-ahead.

use std::collections::VecDeque;

use super::{BlockSource, RawMessage, ReadError};

/// What is done to each wanted message of a block while the block is loaded.
type Mapper<'a, T> = Box<dyn Fn(RawMessage) -> T + Send + Sync + 'a>;

/// A loaded block: its wanted messages (log time, item) in order, and its damage if any.
type Loaded<T> = (Vec<(u64, T)>, Option<ReadError>);

/// Yields `Ok(message)` in log-time order, and `Err` for each damaged block (then goes on), and
/// finally the catalog's error if the file could not be read to its end. `T` is what
/// [`MessageStream::map_ahead`] made of the raw messages (by default, the raw messages).
pub struct MessageStream<'a, T = RawMessage> {
    source: &'a dyn BlockSource,
    /// Block indices sorted by (start time, file order).
    order: Vec<usize>,
    next: usize,
    /// Loaded blocks: their messages (log time, item), sorted, not yet yielded.
    pending: Vec<VecDeque<(u64, T)>>,
    /// Blocks loaded ahead of need (filtered, sorted and mapped), in `order` sequence.
    prefetched: VecDeque<Loaded<T>>,
    errors: VecDeque<ReadError>,
    start_ns: u64,
    channels: Option<Vec<u32>>,
    tail_error_sent: bool,
    prefetch: usize,
    map: Mapper<'a, T>,
}

impl<'a> MessageStream<'a> {
    pub fn new(source: &'a dyn BlockSource) -> Self {
        let blocks = &source.catalog().blocks;
        let mut order: Vec<usize> = (0..blocks.len()).collect();
        order.sort_by_key(|&i| (blocks[i].start_ns, i));
        Self {
            source,
            order,
            next: 0,
            pending: Vec::new(),
            prefetched: VecDeque::new(),
            errors: VecDeque::new(),
            start_ns: 0,
            channels: None,
            tail_error_sent: false,
            prefetch: rayon::current_num_threads().max(1),
            map: Box::new(|m| m),
        }
    }
}

impl<'a, T: Send> MessageStream<'a, T> {
    /// Applies `f` to every message the stream yields while its block is loaded, in the
    /// parallel read-ahead (so `f`, e.g. decoding, runs on all cores, each block on one thread,
    /// right after its decompression). Order, seeking, filtering and errors are those of the
    /// unmapped stream; `f` only sees wanted messages (after `with_channels` and `seek`).
    pub fn map_ahead<U: Send>(self, f: impl Fn(T) -> U + Send + Sync + 'a) -> MessageStream<'a, U>
    where
        T: 'a,
    {
        let old = self.map;
        let convert = |items: Vec<(u64, T)>| -> Vec<(u64, U)> {
            items.into_iter().map(|(t, m)| (t, f(m))).collect()
        };
        let pending = self
            .pending
            .into_iter()
            .map(|q| convert(q.into()).into())
            .collect();
        let prefetched = self
            .prefetched
            .into_iter()
            .map(|(items, e)| (convert(items), e))
            .collect();
        MessageStream {
            source: self.source,
            order: self.order,
            next: self.next,
            pending,
            prefetched,
            errors: self.errors,
            start_ns: self.start_ns,
            channels: self.channels,
            tail_error_sent: self.tail_error_sent,
            prefetch: self.prefetch,
            map: Box::new(move |m| f(old(m))),
        }
    }

    /// Only messages of these channels (the rest are skipped without being copied).
    pub fn with_channels(mut self, channel_ids: impl IntoIterator<Item = u32>) -> Self {
        let mut ids: Vec<u32> = channel_ids.into_iter().collect();
        ids.sort_unstable();
        self.channels = Some(ids);
        // Blocks read ahead were filtered with the old channels: they are loaded again.
        self.prefetched.clear();
        self
    }

    /// How many blocks to decompress at once (default: the rayon pool's size). 1 disables the
    /// read-ahead.
    pub fn with_prefetch(mut self, blocks: usize) -> Self {
        self.prefetch = blocks.max(1);
        self
    }

    /// Repositions the stream: the next message is the first with log time >= `start_ns`.
    pub fn seek(&mut self, start_ns: u64) {
        let blocks = &self.source.catalog().blocks;
        self.start_ns = start_ns;
        self.pending.clear();
        self.prefetched.clear();
        self.errors.clear();
        self.tail_error_sent = false;
        // Blocks entirely before the seek time are skipped; the first needed one may start earlier.
        self.order = (0..blocks.len())
            .filter(|&i| blocks[i].end_ns >= start_ns)
            .collect();
        self.order.sort_by_key(|&i| (blocks[i].start_ns, i));
        self.next = 0;
    }

    /// Loads the next block in `order` (from the read-ahead, refilling it in parallel).
    fn load_next(&mut self) {
        if self.prefetched.is_empty() {
            let end = (self.next + self.prefetch).min(self.order.len());
            let wanted = &self.order[self.next..end];
            let load = Loader {
                source: self.source,
                start_ns: self.start_ns,
                channels: self.channels.as_deref(),
                map: &*self.map,
            };
            let loaded: Vec<_> = if wanted.len() > 1 {
                use rayon::prelude::*;
                // One block per task, so that a worker done early takes the next block.
                wanted
                    .par_iter()
                    .with_max_len(1)
                    .map(|&i| load.block(i))
                    .collect()
            } else {
                wanted.iter().map(|&i| load.block(i)).collect()
            };
            self.prefetched.extend(loaded);
        }
        let Some((messages, error)) = self.prefetched.pop_front() else {
            return;
        };
        self.next += 1;
        if let Some(e) = error {
            self.errors.push_back(e);
        }
        if !messages.is_empty() {
            self.pending.push(messages.into());
        }
    }

    /// Index into `pending` of the block holding the earliest message.
    fn earliest(&self) -> Option<(usize, u64)> {
        self.pending
            .iter()
            .enumerate()
            .filter_map(|(i, q)| q.front().map(|m| (i, m.0)))
            .min_by_key(|&(i, t)| (t, i))
    }
}

/// What the read-ahead's workers need of the stream (shared with them, so no `T` in it).
struct Loader<'s, T> {
    source: &'s dyn BlockSource,
    start_ns: u64,
    channels: Option<&'s [u32]>,
    map: &'s (dyn Fn(RawMessage) -> T + Send + Sync + 's),
}

impl<T> Loader<'_, T> {
    /// Block `index`: its wanted messages sorted by log time (ties in file order), mapped.
    fn block(&self, index: usize) -> Loaded<T> {
        let (mut messages, error) = self.source.load_block(index);
        messages.retain(|m| {
            m.log_time_ns >= self.start_ns
                && self
                    .channels
                    .is_none_or(|c| c.binary_search(&m.channel_id).is_ok())
        });
        messages.sort_by_key(|m| m.log_time_ns);
        let items = messages
            .into_iter()
            .map(|m| (m.log_time_ns, (self.map)(m)))
            .collect();
        (items, error)
    }
}

impl<T: Send> Iterator for MessageStream<'_, T> {
    type Item = Result<T, ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(e) = self.errors.pop_front() {
                return Some(Err(e));
            }
            let blocks = &self.source.catalog().blocks;
            let upcoming = self.order.get(self.next).map(|&i| blocks[i].start_ns);
            match (self.earliest(), upcoming) {
                (Some((_, t)), Some(start)) if start <= t => self.load_next(),
                (None, Some(_)) => self.load_next(),
                (Some((i, _)), _) => {
                    let queue = &mut self.pending[i];
                    let message = queue.pop_front();
                    if queue.is_empty() {
                        self.pending.remove(i);
                    }
                    if let Some((_, m)) = message {
                        return Some(Ok(m));
                    }
                }
                (None, None) => {
                    if self.tail_error_sent {
                        return None;
                    }
                    self.tail_error_sent = true;
                    if let Some(e) = self.source.catalog().error.clone() {
                        return Some(Err(e));
                    }
                    return None;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{BlockInfo, Catalog};
    use bytes::Bytes;

    /// Blocks of (channel, log time) messages; block 2 is damaged after its first message.
    struct Blocks {
        catalog: Catalog,
        blocks: Vec<Vec<(u32, u64)>>,
    }

    impl Blocks {
        fn new(blocks: Vec<Vec<(u32, u64)>>) -> Self {
            let infos = blocks
                .iter()
                .enumerate()
                .map(|(i, b)| BlockInfo {
                    start_ns: b.iter().map(|m| m.1).min().unwrap_or(0),
                    end_ns: b.iter().map(|m| m.1).max().unwrap_or(0),
                    offset: i as u64 * 1000,
                    message_count: Some(b.len() as u64),
                })
                .collect();
            Self {
                catalog: Catalog {
                    blocks: infos,
                    ..Catalog::default()
                },
                blocks,
            }
        }
    }

    impl BlockSource for Blocks {
        fn catalog(&self) -> &Catalog {
            &self.catalog
        }

        fn load_block(&self, index: usize) -> (Vec<RawMessage>, Option<ReadError>) {
            let messages = self.blocks[index]
                .iter()
                .enumerate()
                .map(|(k, &(channel_id, t))| RawMessage {
                    channel_id,
                    log_time_ns: t,
                    publish_time_ns: t,
                    data: Bytes::from(format!("{index}.{k}")),
                    offset: index as u64 * 1000,
                })
                .collect::<Vec<_>>();
            if index == 2 {
                let e = ReadError::new(std::path::Path::new("x"), "block", 2000, "damaged");
                (messages.into_iter().take(1).collect(), Some(e))
            } else {
                (messages, None)
            }
        }
    }

    fn source() -> Blocks {
        // Overlapping blocks, unsorted inside, with ties across and inside blocks.
        Blocks::new(vec![
            vec![(1, 30), (2, 10), (1, 20), (2, 20)],
            vec![(1, 15), (2, 25), (1, 40)],
            vec![(2, 35), (1, 36)],
            vec![(1, 20), (2, 50), (1, 45)],
            vec![],
            vec![(2, 60), (1, 55)],
        ])
    }

    fn names(items: impl Iterator<Item = Result<String, ReadError>>) -> Vec<String> {
        items
            .map(|r| r.unwrap_or_else(|e| format!("err@{}", e.offset)))
            .collect()
    }

    fn raw_names(stream: MessageStream<'_>) -> Vec<String> {
        names(stream.map(|r| r.map(|m| String::from_utf8_lossy(&m.data).into_owned())))
    }

    #[test]
    fn stream_is_in_log_time_order_with_ties_in_file_order_and_errors_in_place() {
        let src = source();
        for prefetch in [1, 2, 3, 8] {
            let got = raw_names(MessageStream::new(&src).with_prefetch(prefetch));
            assert_eq!(
                got,
                [
                    "0.1", "1.0", "0.2", "0.3", "3.0", "1.1", "0.0", "err@2000", "2.0", "1.2",
                    "3.2", "3.1", "5.1", "5.0"
                ],
                "prefetch {prefetch}"
            );
        }
    }

    #[test]
    fn mapping_in_the_read_ahead_yields_what_mapping_afterwards_does() {
        let src = source();
        let label =
            |m: RawMessage| format!("{}@{}", String::from_utf8_lossy(&m.data), m.log_time_ns);
        for prefetch in [1, 2, 5] {
            for channels in [None, Some(vec![1u32]), Some(vec![2])] {
                for seek in [None, Some(0), Some(21), Some(46), Some(99)] {
                    let make = || {
                        let mut s = MessageStream::new(&src).with_prefetch(prefetch);
                        if let Some(c) = &channels {
                            s = s.with_channels(c.clone());
                        }
                        if let Some(t) = seek {
                            s.seek(t);
                        }
                        s
                    };
                    let after = names(make().map(|r| r.map(label)));
                    let ahead = names(make().map_ahead(label).map_ahead(|s| s));
                    assert_eq!(
                        ahead, after,
                        "prefetch {prefetch} channels {channels:?} seek {seek:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn map_ahead_mid_stream_and_seek_after_it_keep_the_order() {
        let src = source();
        let label = |m: RawMessage| String::from_utf8_lossy(&m.data).into_owned();
        let mut plain = MessageStream::new(&src).with_prefetch(3);
        let first: Vec<_> = plain.by_ref().take(3).map(|r| r.map(label)).collect();
        let mut rest = plain.map_ahead(label);
        let mut all = names(first.into_iter());
        all.extend(names(rest.by_ref()));
        assert_eq!(all, raw_names(MessageStream::new(&src)));
        rest.seek(40);
        assert_eq!(names(rest), ["1.2", "3.2", "3.1", "5.1", "5.0"]);
    }
}
