# train_run's summary: the run in this folder is finished
epochs_run: 600
best_mean_return: 3273.243686519563
final_mean_return: 2896.106339839399
final_success_rate: 0
seconds: 2456.2594204589304
total_seconds: 2440.577400000001
validation_seconds: 550.202226025
best_checkpoint: 'results/curriculum/mix13/runs/blind/checkpoints/best.pt'
best_val_checkpoint: 'results/curriculum/mix13/runs/blind/checkpoints/best_val.pt'
best_val_epoch: 50
best_val_successes: 5
best_val_drones: 52
final_checkpoint: 'results/curriculum/mix13/runs/blind/checkpoints/final.pt'
metrics_csv: 'results/curriculum/mix13/runs/blind/metrics.csv'
