//! Timestamp queries.

use std::sync::Arc;

use ash::vk;

use super::device::Device;
use crate::error::{Error, Result};

/// Timestamp queries, read back in nanoseconds.
pub struct QueryPool {
    device: Arc<Device>,
    pub(crate) raw: vk::QueryPool,
    pub(crate) count: u32,
}

impl QueryPool {
    pub fn timestamps(device: &Arc<Device>, count: u32) -> Result<QueryPool> {
        let info = vk::QueryPoolCreateInfo::default()
            .query_type(vk::QueryType::TIMESTAMP)
            .query_count(count);
        // SAFETY: valid create info on a live device.
        let raw = unsafe { device.raw.create_query_pool(&info, None) }
            .map_err(Error::vk("vkCreateQueryPool"))?;
        Ok(QueryPool {
            device: Arc::clone(device),
            raw,
            count,
        })
    }

    /// Every timestamp in nanoseconds, after the submission that wrote them completed.
    pub fn read_ns(&self) -> Result<Vec<f64>> {
        let mut ticks = vec![0u64; self.count as usize];
        // SAFETY: the writing submission has completed (Recorder::submit waits).
        unsafe {
            self.device.raw.get_query_pool_results(
                self.raw,
                0,
                &mut ticks,
                vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
            )
        }
        .map_err(Error::vk("vkGetQueryPoolResults"))?;
        let period = self.device.timestamp_period() as f64;
        Ok(ticks.iter().map(|&t| t as f64 * period).collect())
    }
}

impl QueryPool {
    /// Milliseconds between consecutive timestamps.
    pub fn elapsed_ms(&self) -> Result<Vec<f64>> {
        let ns = self.read_ns()?;
        Ok(ns
            .windows(2)
            .map(|w| (w[1] - w[0]).max(0.0) / 1e6)
            .collect())
    }
}

impl Drop for QueryPool {
    fn drop(&mut self) {
        // SAFETY: no pending work uses the pool.
        unsafe { self.device.raw.destroy_query_pool(self.raw, None) };
    }
}
