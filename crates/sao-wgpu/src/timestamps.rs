//! GPU timestamps per pass, when [`crate::SaoPassDescriptor::timestamps`] asks for them (the
//! device must have `Features::TIMESTAMP_QUERY`): each pass an encode records (the four of
//! DESIGN §3, the blur twice, and the depth step's two conditioning passes, half
//! resolution's half depth and upsample and temporal accumulation where the settings ask for
//! them) writes a timestamp at its start and end, in
//! consecutive query slots in the order they run; [`crate::SaoPass::read_timings`] turns them
//! into [`sao::PassTimings`], the type the CPU path reports, so `sao bench` can print both
//! alike (the half depth counts toward `upsample`, as on the CPU).
//!
//! Reading never blocks: the readback buffer is mapped by `CommandEncoder::map_buffer_on_submit`,
//! and `read_timings` polls the device without waiting and returns `None` until the mapping
//! is done. While one encode's timings wait to be read, later encodes are not timed (the
//! buffer is busy); so with several encodes per submit, the first one is timed.
//!
//! On Mesa's lavapipe (a CPU "GPU") the timestamps are written when the commands are queued,
//! not when llvmpipe has run the compute work, so the per-pass split and even the total are
//! far too small there: quote the wall-clock time ([`crate::GpuFrame::submit_to_done`]) on
//! lavapipe, and the timestamps on real GPUs.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use sao::PassTimings;

use crate::error::{Error, Result};

/// A pass that can be timed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TimedPass {
    Condition,
    Csz,
    HalfDepth,
    Pyramid,
    Obscurance,
    BlurH,
    BlurV,
    Upsample,
    Temporal,
}

/// At most this many passes a frame.
const PASSES: u32 = 11;
const QUERIES: u32 = 2 * PASSES;
const BYTES: u64 = QUERIES as u64 * 8;

/// The outcome of the readback's mapping, set by the `map_buffer_on_submit` callback.
type MapSlot = Arc<Mutex<Option<std::result::Result<(), wgpu::BufferAsyncError>>>>;

/// One encode's timestamps on their way back: the passes in slot order, and the mapping.
#[derive(Debug)]
struct Pending {
    passes: Vec<TimedPass>,
    mapped: MapSlot,
}

/// Query set and buffers for one encode's timestamps.
#[derive(Debug)]
pub(crate) struct Timestamps {
    query_set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// The passes of the encode being recorded, in slot order; empty when it is not timed.
    order: Vec<TimedPass>,
    /// The last timed encode, until [`Timestamps::read`] has read it.
    pending: Option<Pending>,
}

impl Timestamps {
    /// Query set and buffers; the caller has checked for `TIMESTAMP_QUERY`.
    pub(crate) fn new(device: &wgpu::Device) -> Timestamps {
        let query_set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("sao.timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: QUERIES,
        });
        let resolve = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.timestamps.resolve"),
            size: BYTES,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.timestamps.readback"),
            size: BYTES,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Timestamps {
            query_set,
            resolve,
            readback,
            order: Vec::with_capacity(PASSES as usize),
            pending: None,
        }
    }

    /// Forgets a pending readback whose encoder was dropped unsubmitted: the callback, which
    /// holds the only other reference to the slot, is gone without having run.
    fn drop_abandoned(&mut self) {
        if let Some(p) = &self.pending {
            let abandoned = Arc::strong_count(&p.mapped) == 1
                && p.mapped.lock().unwrap_or_else(|e| e.into_inner()).is_none();
            if abandoned {
                self.pending = None;
            }
        }
    }

    /// Starts an encode that records `passes`, in this order (at most [`PASSES`]). It is
    /// timed only when no earlier encode's timings wait to be read; true if it is.
    pub(crate) fn begin(&mut self, passes: &[TimedPass]) -> bool {
        assert!(passes.len() <= PASSES as usize, "more passes than query slots");
        self.drop_abandoned();
        self.order.clear();
        if self.pending.is_none() {
            self.order.extend_from_slice(passes);
        }
        !self.order.is_empty()
    }

    fn slot(&self, pass: TimedPass) -> Option<u32> {
        let index = self.order.iter().position(|&p| p == pass)?;
        Some(index as u32)
    }

    /// Timestamp writes for a compute pass of this encode (`None` when it is not timed).
    pub(crate) fn compute(&self, pass: TimedPass) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let index = self.slot(pass)?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        })
    }

    /// Timestamp writes for a render pass of this encode (`None` when it is not timed).
    pub(crate) fn render(&self, pass: TimedPass) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let index = self.slot(pass)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: &self.query_set,
            beginning_of_pass_write_index: Some(2 * index),
            end_of_pass_write_index: Some(2 * index + 1),
        })
    }

    /// Records, after the passes of a timed encode, the resolve of the slots it wrote (unwritten
    /// slots are never resolved), the copy into the mappable buffer and its mapping once the
    /// encoder is submitted.
    pub(crate) fn resolve(&mut self, encoder: &mut wgpu::CommandEncoder) {
        if self.order.is_empty() {
            return;
        }
        let queries = 2 * self.order.len() as u32;
        encoder.resolve_query_set(&self.query_set, 0..queries, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, queries as u64 * 8);
        let mapped: MapSlot = Arc::default();
        let slot = Arc::clone(&mapped);
        encoder.map_buffer_on_submit(&self.readback, wgpu::MapMode::Read, .., move |r| {
            *slot.lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
        });
        self.pending = Some(Pending {
            passes: std::mem::take(&mut self.order),
            mapped,
        });
    }

    /// The per-pass times of the last timed encode, once its submission is done and the
    /// readback mapped; `None` before (never waits: it polls the device once).
    pub(crate) fn read(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Option<PassTimings>> {
        self.drop_abandoned();
        let Some(pending) = &self.pending else {
            return Ok(None);
        };
        // Runs the callbacks of finished work without waiting for unfinished work.
        device.poll(wgpu::PollType::Poll)?;
        let outcome = pending.mapped.lock().unwrap_or_else(|e| e.into_inner()).take();
        let Some(outcome) = outcome else {
            return Ok(None);
        };
        let pending = self.pending.take().expect("checked above");
        outcome?;
        let ticks: Vec<u64> = {
            let view = self
                .readback
                .get_mapped_range(..)
                .map_err(|e| Error::Validation(e.to_string()))?;
            bytemuck::pod_collect_to_vec(&view)
        };
        self.readback.unmap();
        let period = queue.get_timestamp_period() as f64;
        let mut t = PassTimings::default();
        for (i, pass) in pending.passes.iter().enumerate() {
            let ns = ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period;
            let d = Duration::from_nanos(ns.round() as u64);
            match pass {
                TimedPass::Condition => t.condition += d,
                TimedPass::Csz => t.csz += d,
                TimedPass::Pyramid => t.pyramid += d,
                TimedPass::Obscurance => t.obscurance += d,
                TimedPass::BlurH => t.blur_h += d,
                TimedPass::BlurV => t.blur_v += d,
                TimedPass::HalfDepth | TimedPass::Upsample => t.upsample += d,
                TimedPass::Temporal => t.temporal += d,
            }
        }
        Ok(Some(t))
    }
}
