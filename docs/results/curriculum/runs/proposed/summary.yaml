# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 4098.552476885318
final_mean_return: 4057.6154679059982
final_success_rate: 0.94
seconds: 2556.3387258259518
total_seconds: 2534.987199999998
validation_seconds: 471.2192668119999
best_checkpoint: 'results/curriculum/mix13/runs/proposed/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/mix13/runs/proposed/checkpoints/best_val.pt'
best_val_epoch: 525
best_val_successes: 52
best_val_drones: 52
final_checkpoint: 'results/curriculum/mix13/runs/proposed/checkpoints/final.pt'
metrics_csv: 'results/curriculum/mix13/runs/proposed/metrics.csv'
