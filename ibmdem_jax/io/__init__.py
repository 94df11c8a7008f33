"""Output: HDF5 run files (:mod:`.hdf5`), field snapshots (:mod:`.snapshots`), the
XDMF sidecar (:mod:`.xdmf`), recording and checkpoints (:mod:`.recording`),
resuming (:mod:`.resume`) and JSON summaries (:mod:`.summary`); docs/output.md."""
