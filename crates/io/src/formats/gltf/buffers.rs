//! The binary data of a glTF file, with every accessor's byte range checked so
//! that reading it cannot go out of bounds.

use std::path::Path;

use gltf::buffer::Source;

use crate::IoError;

/// The file's buffers, in buffer-index order.
pub(crate) struct Buffers(pub(crate) Vec<Vec<u8>>);

impl Buffers {
    /// Gathers the buffers of `gltf`: the GLB binary chunk, or files beside `path`.
    pub(crate) fn load(gltf: &mut gltf::Gltf, path: &Path) -> Result<Self, IoError> {
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        let mut blob = gltf.blob.take();
        let mut data = Vec::new();
        for buffer in gltf.document.buffers() {
            let bytes = match buffer.source() {
                Source::Bin => blob.take().ok_or_else(|| {
                    parse(
                        path,
                        format!(
                            "buffer {} refers to a GLB binary chunk the file does not have",
                            buffer.index()
                        ),
                    )
                })?,
                Source::Uri(uri) if uri.starts_with("data:") => {
                    return Err(IoError::Unsupported {
                        path: path.to_owned(),
                        message: format!(
                            "buffer {} is embedded as a data URI, which is not supported; save the file as .glb or with a separate .bin",
                            buffer.index()
                        ),
                    });
                }
                Source::Uri(uri) => {
                    let file = base.join(uri);
                    std::fs::read(&file).map_err(|source| IoError::Io { path: file, source })?
                }
            };
            if bytes.len() < buffer.length() {
                return Err(parse(
                    path,
                    format!(
                        "buffer {} declares {} bytes but has {}",
                        buffer.index(),
                        buffer.length(),
                        bytes.len()
                    ),
                ));
            }
            data.push(bytes);
        }
        let buffers = Self(data);
        buffers.check_accessors(&gltf.document, path)?;
        super::semantics::check_semantics(&gltf.document, path)?;
        Ok(buffers)
    }

    /// The data of a buffer, for the gltf crate's readers.
    pub(crate) fn get(&self, buffer: gltf::Buffer<'_>) -> Option<&[u8]> {
        self.0.get(buffer.index()).map(Vec::as_slice)
    }

    fn check_view(&self, view: &gltf::buffer::View<'_>, path: &Path) -> Result<(), IoError> {
        let len = self.0.get(view.buffer().index()).map_or(0, Vec::len);
        let end = view.offset().checked_add(view.length());
        if end.is_none_or(|end| end > len) {
            return Err(parse(
                path,
                format!(
                    "buffer view {} (bytes {}..+{}) runs past its buffer's {len} bytes",
                    view.index(),
                    view.offset(),
                    view.length()
                ),
            ));
        }
        Ok(())
    }

    fn check_range(
        &self,
        view: &gltf::buffer::View<'_>,
        offset: usize,
        count: usize,
        size: usize,
        what: &str,
        path: &Path,
    ) -> Result<(), IoError> {
        self.check_view(view, path)?;
        if count == 0 {
            return Ok(());
        }
        if let Some(stride) = view.stride().filter(|&s| s < size) {
            // The gltf crate's readers assert on it.
            return Err(parse(
                path,
                format!(
                    "{what}: buffer view {} has a byte stride of {stride}, less than one element ({size} bytes)",
                    view.index()
                ),
            ));
        }
        let stride = view.stride().unwrap_or(size);
        let needed = (count - 1)
            .checked_mul(stride)
            .and_then(|n| n.checked_add(size))
            .and_then(|n| n.checked_add(offset));
        if needed.is_none_or(|n| n > view.length()) {
            return Err(parse(
                path,
                format!(
                    "{what}: {count} elements of {size} bytes from offset {offset} do not fit in buffer view {} ({} bytes)",
                    view.index(),
                    view.length()
                ),
            ));
        }
        Ok(())
    }

    fn check_accessors(&self, document: &gltf::Document, path: &Path) -> Result<(), IoError> {
        for accessor in document.accessors() {
            let what = format!("accessor {}", accessor.index());
            if let Some(view) = accessor.view() {
                self.check_range(
                    &view,
                    accessor.offset(),
                    accessor.count(),
                    accessor.size(),
                    &what,
                    path,
                )?;
            }
            if let Some(sparse) = accessor.sparse() {
                let count = sparse.count();
                let indices = sparse.indices();
                let index_size = match indices.index_type() {
                    gltf::accessor::sparse::IndexType::U8 => 1,
                    gltf::accessor::sparse::IndexType::U16 => 2,
                    gltf::accessor::sparse::IndexType::U32 => 4,
                };
                self.check_range(
                    &indices.view(),
                    indices.offset(),
                    count,
                    index_size,
                    &what,
                    path,
                )?;
                let values = sparse.values();
                self.check_range(
                    &values.view(),
                    values.offset(),
                    count,
                    accessor.size(),
                    &what,
                    path,
                )?;
            }
        }
        Ok(())
    }
}

pub(crate) fn parse(path: &Path, message: String) -> IoError {
    IoError::Parse {
        path: path.to_owned(),
        line: None,
        message,
    }
}
