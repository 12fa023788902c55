# Paper Tables I and II as data (their text is the paper's); Table III is written from the resolved
# scenario config, never retyped.
name: paper_tables
table_I:   # Representative FoV classes, sensing modalities, and applications
  - {sensor: "Infrared presence sensor / PIR", fov_deg: 60, use_cases: "Smart-home presence sensing, gas/fire alert support, occupancy-aware heating, ventilation, and lighting control, and localized indoor monitoring."}
  - {sensor: "Panoramic intruder detector; fisheye camera", fov_deg: 180, use_cases: "Smart-campus safety, indoor surveillance, museum guide and exhibition monitoring, and medical or asset facility supervision/assistance."}
  - {sensor: "Omnidirectional sensors; 360° LiDAR/radar (isotropic FoV)", fov_deg: 360, use_cases: "Automated warehousing, hospital instrument inventory and positioning, airport/shipping asset tracking, personal-belongings finding, and smart-agriculture or warehouse-scale monitoring."}
table_II:  # Representative A-IoT use cases and f_max mapping
  - {f_max: 0.001, use_case: "Pressure powered switch", average_energy: "< 0.1 µW", peak_energy: "< 100 µW"}
  - {f_max: 0.01, use_case: "Museum guide", average_energy: "< 1 µW", peak_energy: "< 100 µW"}
  - {f_max: 0.1, use_case: "Smart Agriculture", average_energy: "< 100 µW", peak_energy: "< 1 mW"}
