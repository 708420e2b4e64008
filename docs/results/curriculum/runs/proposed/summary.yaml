# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 4169.304722547531
final_mean_return: 4131.051001062393
final_success_rate: 0.98
seconds: 2673.255606493007
total_seconds: 2653.368200000001
validation_seconds: 428.25072355
best_checkpoint: 'results/curriculum/ab/runs/proposed/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/ab/runs/proposed/checkpoints/best_val.pt'
best_val_epoch: 525
best_val_successes: 30
best_val_drones: 30
final_checkpoint: 'results/curriculum/ab/runs/proposed/checkpoints/final.pt'
metrics_csv: 'results/curriculum/ab/runs/proposed/metrics.csv'
