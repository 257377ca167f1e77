# weaver data config of the toy event-level ParT (models/part_toy_seed{1,2,3}.onnx).
# Derived from the paper's hh4b_138cls_weaver_data_config.yaml: the same new variables,
# inputs, transforms and padding modes, but 128 particles instead of 256 (so that it trains on
# one CPU thread; the toy lists the hard-process particles first, about 98% of their pT lies in
# the first 128), and the 138-class label written compactly (same classes as the paper's
# nested ak.where: see below; training/check_part_labels.py checks they agree). Written by
# hand; training/train_part.py trains with it and the ParTClassifier module reads it.

selection: >-
   (gen_dihiggs_mass > -1)

new_variables:
   ### [format] name: formula
   part_pt: np.hypot(part_px, part_py)
   part_pt_log: np.log(part_pt)
   part_e_log: np.log(part_energy)
   part_logptrel: np.log(part_pt/pfcand_sum_pt)
   part_logerel: np.log(part_energy/pfcand_sum_energy)
   part_deltaR: np.hypot(part_deta, part_dphi)
   part_d0: np.tanh(part_d0val)
   part_dz: np.tanh(part_dzval)
   part_isElectron: (part_pid == 11) | (part_pid == -11)
   part_isMuon: (part_pid == 13) | (part_pid == -13)
   part_isPhoton: part_pid == 22
   part_isNeutralHadron: (part_charge == 0) & (part_pid != 22)
   part_isChargedHadron: (part_charge != 0) & ~part_isElectron & ~part_isMuon

   part_mask: ak.ones_like(part_energy)

   # labels: 16 x 16 grid of 10 GeV cells over [40, 200] GeV (the first cell [40, 50], then
   # (50, 60], ..., (190, 200]); cell index i of each Higgs mass, class k of the unordered pair
   # (lo, hi) = (min, max) in the upper triangle, row-major: k = 16 lo - lo (lo - 1) / 2 + hi - lo
   # (0..135); outside the grid 136 = QCD (process_index == 0), 137 = other (ttbar).
   gen_higgs1_cell: >-
      1*(gen_higgs1_mass > 50) + 1*(gen_higgs1_mass > 60) + 1*(gen_higgs1_mass > 70) + 1*(gen_higgs1_mass > 80) + 1*(gen_higgs1_mass > 90) + 1*(gen_higgs1_mass > 100) + 1*(gen_higgs1_mass > 110) + 1*(gen_higgs1_mass > 120) + 1*(gen_higgs1_mass > 130) + 1*(gen_higgs1_mass > 140) + 1*(gen_higgs1_mass > 150) + 1*(gen_higgs1_mass > 160) + 1*(gen_higgs1_mass > 170) + 1*(gen_higgs1_mass > 180) + 1*(gen_higgs1_mass > 190)
   gen_higgs2_cell: >-
      1*(gen_higgs2_mass > 50) + 1*(gen_higgs2_mass > 60) + 1*(gen_higgs2_mass > 70) + 1*(gen_higgs2_mass > 80) + 1*(gen_higgs2_mass > 90) + 1*(gen_higgs2_mass > 100) + 1*(gen_higgs2_mass > 110) + 1*(gen_higgs2_mass > 120) + 1*(gen_higgs2_mass > 130) + 1*(gen_higgs2_mass > 140) + 1*(gen_higgs2_mass > 150) + 1*(gen_higgs2_mass > 160) + 1*(gen_higgs2_mass > 170) + 1*(gen_higgs2_mass > 180) + 1*(gen_higgs2_mass > 190)
   gen_higgs_cell_lo: ak.where(gen_higgs1_cell < gen_higgs2_cell, gen_higgs1_cell, gen_higgs2_cell)
   gen_higgs_cell_hi: ak.where(gen_higgs1_cell < gen_higgs2_cell, gen_higgs2_cell, gen_higgs1_cell)
   gen_higgs_masses_label: >-
      ak.where((gen_higgs1_mass < 40) | (gen_higgs1_mass > 200) | (gen_higgs2_mass < 40) | (gen_higgs2_mass > 200),
         ak.where((process_index == 0), 136, 137),
         16 * gen_higgs_cell_lo - gen_higgs_cell_lo * (gen_higgs_cell_lo - 1) / 2 + gen_higgs_cell_hi - gen_higgs_cell_lo)

preprocess:
  method: manual
  data_fraction: 0.5

inputs:
   pf_points:
      length: 128
      pad_mode: wrap
      vars:
         - [part_eta, null]
         - [part_phi, null]
   pf_features:
      length: 128
      pad_mode: wrap
      vars:
      ### [var_name, subtract_by, multiply_by, clip_min (-5), clip_max (5), pad_value (0)]
         - [part_pt_log, 1.7, 0.7]
         - [part_e_log, 2.0, 0.7]
         - [part_logptrel, -4.7, 0.7]
         - [part_logerel, -4.7, 0.7]
         - [part_deltaR, 0.2, 4.0]
         - [part_charge, null]
         - [part_isChargedHadron, null]
         - [part_isNeutralHadron, null]
         - [part_isPhoton, null]
         - [part_isElectron, null]
         - [part_isMuon, null]
         - [part_d0, null]
         - [part_d0err, 0, 1, 0, 1]
         - [part_dz, null]
         - [part_dzerr, 0, 1, 0, 1]
         - [part_deta, null]
         - [part_dphi, null]
         - [part_eta, null]
         - [part_phi, null]
   pf_vectors:
      length: 128
      pad_mode: wrap
      vars:
         - [part_px, null]
         - [part_py, null]
         - [part_pz, null]
         - [part_energy, null]
   pf_mask:
      length: 128
      pad_mode: constant
      vars:
         - [part_mask, null]

labels:
   type: custom
   value:
      truth_label: gen_higgs_masses_label

observers:
   - process_index
   - gen_higgs1_mass
   - gen_higgs2_mass
