# The default campaign (`bushing simulate`, `rig_emulator`): the paper's Table 1, then the
# validation suite, in one continuous history at 100 Hz (override with --rate).
name: campaign
sample_rate: 100 Hz
lead_in: 1 s
include: [paper_table1.yaml, validation.yaml]
