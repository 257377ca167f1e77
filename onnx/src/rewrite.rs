//! The loop the loader's graph passes share: find a node to rewrite, patch it, repeat.

use tract_onnx::prelude::*;

/// Rewrites `model` until `find` accepts no node; returns how many patches it applied.
///
/// `find(model, id)` says whether node `id` starts a rewrite, and with what; `patch` builds
/// the patch that replaces it. Nodes are tried in evaluation order, again from the start
/// after every patch: a patch renumbers the nodes, and `compact` drops the replaced ones and
/// keeps the rest in evaluation order (so the head of a chain is found before its tail).
pub fn rewrite_all<T>(
    model: &mut TypedModel,
    find: impl Fn(&TypedModel, usize) -> TractResult<Option<T>>,
    patch: impl Fn(&TypedModel, usize, T) -> TractResult<TypedModelPatch>,
) -> TractResult<usize> {
    let mut applied = 0;
    loop {
        let mut found = None;
        for id in 0..model.nodes().len() {
            if let Some(what) = find(model, id)? {
                found = Some((id, what));
                break;
            }
        }
        let Some((id, what)) = found else {
            return Ok(applied);
        };
        patch(model, id, what)?.apply(model)?;
        model.compact()?;
        applied += 1;
    }
}
