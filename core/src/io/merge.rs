//! One log-time ordered, lazy stream of raw messages across every channel and block of a file.
//!
//! Owns ordering and seeking: blocks are loaded only when the next message could come from
//! them (a block is needed once its earliest log time is not after the earliest pending
//! message), so memory holds a few blocks, not the file. Blocks that will be needed next are
//! decompressed in parallel (rayon) ahead of time. Ties in log time keep file order. Damage in
//! a block is reported in the stream where the block would have been, and the stream goes on.

use std::collections::VecDeque;

use super::{BlockSource, RawMessage, ReadError};

/// Yields `Ok(message)` in log-time order, and `Err` for each damaged block (then goes on), and
/// finally the catalog's error if the file could not be read to its end.
pub struct MessageStream<'a> {
    source: &'a dyn BlockSource,
    /// Block indices sorted by (start time, file order).
    order: Vec<usize>,
    next: usize,
    /// Loaded blocks: their messages, sorted, not yet yielded.
    pending: Vec<VecDeque<RawMessage>>,
    /// Blocks decompressed ahead of need, in `order` sequence.
    prefetched: VecDeque<(Vec<RawMessage>, Option<ReadError>)>,
    errors: VecDeque<ReadError>,
    start_ns: u64,
    channels: Option<Vec<u32>>,
    tail_error_sent: bool,
    prefetch: usize,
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
        }
    }

    /// Only messages of these channels (the rest are skipped without being copied).
    pub fn with_channels(mut self, channel_ids: impl IntoIterator<Item = u32>) -> Self {
        let mut ids: Vec<u32> = channel_ids.into_iter().collect();
        ids.sort_unstable();
        self.channels = Some(ids);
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

    fn wanted(&self, m: &RawMessage) -> bool {
        m.log_time_ns >= self.start_ns
            && self
                .channels
                .as_ref()
                .is_none_or(|c| c.binary_search(&m.channel_id).is_ok())
    }

    /// Loads the next block in `order` (from the read-ahead, refilling it in parallel).
    fn load_next(&mut self) {
        if self.prefetched.is_empty() {
            let end = (self.next + self.prefetch).min(self.order.len());
            let wanted = &self.order[self.next..end];
            let source = self.source;
            let loaded: Vec<_> = if wanted.len() > 1 {
                use rayon::prelude::*;
                wanted.par_iter().map(|&i| source.load_block(i)).collect()
            } else {
                wanted.iter().map(|&i| source.load_block(i)).collect()
            };
            self.prefetched.extend(loaded);
        }
        let Some((mut messages, error)) = self.prefetched.pop_front() else {
            return;
        };
        self.next += 1;
        if let Some(e) = error {
            self.errors.push_back(e);
        }
        messages.retain(|m| self.wanted(m));
        messages.sort_by_key(|m| m.log_time_ns);
        if !messages.is_empty() {
            self.pending.push(messages.into());
        }
    }

    /// Index into `pending` of the block holding the earliest message.
    fn earliest(&self) -> Option<(usize, u64)> {
        self.pending
            .iter()
            .enumerate()
            .filter_map(|(i, q)| q.front().map(|m| (i, m.log_time_ns)))
            .min_by_key(|&(i, t)| (t, i))
    }
}

impl Iterator for MessageStream<'_> {
    type Item = Result<RawMessage, ReadError>;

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
                    if let Some(m) = message {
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
