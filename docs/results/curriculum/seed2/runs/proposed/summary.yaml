# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 4195.500800478459
final_mean_return: 4177.054961943626
final_success_rate: 0.99
seconds: 1244.7260427390095
total_seconds: 1230.3316000000013
validation_seconds: 165.791936667
best_checkpoint: 'results/curriculum/seed2/runs/proposed/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/seed2/runs/proposed/checkpoints/best_val.pt'
best_val_epoch: 575
best_val_successes: 30
best_val_drones: 30
final_checkpoint: 'results/curriculum/seed2/runs/proposed/checkpoints/final.pt'
metrics_csv: 'results/curriculum/seed2/runs/proposed/metrics.csv'
