//! A GPU buffer reused from frame to frame: rewritten in place, and reallocated (to the next
//! power of two) only when the data outgrows it.

/// A growable buffer of one usage.
pub struct GrowBuffer {
    label: &'static str,
    usage: wgpu::BufferUsages,
    buffer: wgpu::Buffer,
    capacity_bytes: u64,
    len_bytes: u64,
}

impl GrowBuffer {
    /// An empty buffer with room for `capacity_bytes`.
    pub fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages, capacity_bytes: u64) -> Self {
        let capacity_bytes = capacity_bytes.max(256).next_power_of_two();
        Self {
            label,
            usage,
            buffer: Self::allocate(device, label, usage, capacity_bytes),
            capacity_bytes,
            len_bytes: 0,
        }
    }

    fn allocate(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages, size: u64) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    /// Replaces the contents with `bytes`.
    pub fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, bytes: &[u8]) {
        let len = bytes.len() as u64;
        if len > self.capacity_bytes {
            self.capacity_bytes = len.next_power_of_two();
            self.buffer = Self::allocate(device, self.label, self.usage, self.capacity_bytes);
        }
        // write_buffer needs a multiple of 4 bytes; every element type here is made of f32/u32.
        if len > 0 {
            queue.write_buffer(&self.buffer, 0, bytes);
        }
        self.len_bytes = len;
    }

    /// The written part.
    pub fn slice(&self) -> wgpu::BufferSlice<'_> {
        self.buffer.slice(..self.len_bytes.max(4))
    }

    /// Bytes written.
    pub fn len_bytes(&self) -> u64 {
        self.len_bytes
    }

    /// Bytes allocated.
    pub fn capacity_bytes(&self) -> u64 {
        self.capacity_bytes
    }
}
